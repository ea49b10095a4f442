//! The linear-SVM test (§5.3.1, "liblinear"; E15: it computes w and b): a
//! binary linear SVM fitted on the test's balanced subsample restricted to its
//! `n_f` random features; the bit is 1 where the SVM says "rest".
//!
//! Solver: dual coordinate descent (Hsieh, Chang, Lin, Keerthi, Sundararajan,
//! "A dual coordinate descent method for large-scale linear SVM", ICML 2008,
//! Algorithm 1), the method of liblinear's `solve_l2r_l1l2_svc`
//! (`cjlin1/liblinear linear.cpp`), for the L1 (hinge) or L2 (squared hinge)
//! loss, with the bias learnt as the weight of a constant feature 1 (liblinear
//! `-B 1`), a seeded random order each pass, and liblinear's stopping rule on
//! the projected-gradient spread. No shrinking: a subsample has 2·n_P ≤ 500
//! rows of ≤ 8 features, far below where shrinking pays.
//!
//! Written by hand rather than taken from a crate: no well-kept small crate
//! does it (linfa-svm and smartcore solve the kernel dual with SMO, a different
//! and much slower algorithm for this; the `liblinear` crate builds and binds
//! the C library), and the solver is ~60 lines of published arithmetic,
//! checked below against the primal optimum. The thesis used liblinear's
//! Crammer–Singer solver; for two classes it is the hinge-loss SVM with C
//! doubled, so [`SvmLoss::Hinge`] is the default.

use rand_chacha::ChaCha8Rng;

use super::params::{LinearSvmParams, SvmLoss};
use super::test_bank::{LinearTest, Subsample, below};

/// A projected gradient smaller than this does not move α (liblinear's 1e-12).
const PG_ZERO: f64 = 1e-12;

/// Fits the SVM (+1 for `sub.pos`, −1 for `sub.neg`) and returns `(w, b)` of
/// the decision function `wᵀz + b` over the restricted row `z`.
pub(super) fn train(
    sub: &Subsample,
    params: &LinearSvmParams,
    rng: &mut ChaCha8Rng,
) -> (Vec<f64>, f64) {
    let p = sub.n_f;
    let rows: Vec<(&[f64], f64)> = sub
        .pos
        .chunks_exact(p.max(1))
        .map(|r| (r, 1.0))
        .chain(sub.neg.chunks_exact(p.max(1)).map(|r| (r, -1.0)))
        .collect();
    let m = rows.len();
    // Hsieh et al. Table 1: L1 loss U = C, D_ii = 0; L2 loss U = ∞, D_ii = 1/(2C).
    let (upper, diag) = match params.loss {
        SvmLoss::Hinge => (params.c, 0.0),
        SvmLoss::SquaredHinge => (f64::INFINITY, 0.5 / params.c),
    };
    // Q̄_ii = ‖(z_i, 1)‖² + D_ii ≥ 1.
    let qd: Vec<f64> = rows
        .iter()
        .map(|(z, _)| z.iter().map(|v| v * v).sum::<f64>() + 1.0 + diag)
        .collect();
    let mut alpha = vec![0.0; m];
    let mut w = vec![0.0; p];
    let mut b = 0.0;
    let mut order: Vec<usize> = (0..m).collect();
    for _ in 0..params.max_iter {
        for i in 0..m {
            let j = i + below(rng, m - i);
            order.swap(i, j);
        }
        let (mut pg_max, mut pg_min) = (f64::NEG_INFINITY, f64::INFINITY);
        for &i in &order {
            let (z, y) = rows[i];
            let f: f64 = z.iter().zip(&w).map(|(a, c)| a * c).sum::<f64>() + b;
            let g = y * f - 1.0 + diag * alpha[i];
            let pg = if alpha[i] == 0.0 {
                g.min(0.0)
            } else if alpha[i] == upper {
                g.max(0.0)
            } else {
                g
            };
            pg_max = pg_max.max(pg);
            pg_min = pg_min.min(pg);
            if pg.abs() > PG_ZERO {
                let old = alpha[i];
                alpha[i] = (old - g / qd[i]).clamp(0.0, upper);
                let step = (alpha[i] - old) * y;
                for (wk, zk) in w.iter_mut().zip(z) {
                    *wk += step * zk;
                }
                b += step;
            }
        }
        if pg_max - pg_min <= params.tolerance {
            break;
        }
    }
    (w, b)
}

/// The test: bit 1 iff `wᵀz + b < 0`, the SVM's "rest" side.
pub(super) fn fit(
    sub: &Subsample,
    features: Vec<u32>,
    params: &LinearSvmParams,
    rng: &mut ChaCha8Rng,
) -> LinearTest {
    let (weights, bias) = train(sub, params, rng);
    LinearTest {
        features,
        weights,
        bias,
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    fn sub(pos: &[[f64; 2]], neg: &[[f64; 2]]) -> Subsample {
        Subsample {
            n_f: 2,
            pos: pos.iter().flatten().copied().collect(),
            neg: neg.iter().flatten().copied().collect(),
        }
    }

    /// Primal objective ½‖(w, b)‖² + C Σ loss(1 − y(wᵀz + b)).
    fn primal(s: &Subsample, w: &[f64], b: f64, p: &LinearSvmParams) -> f64 {
        let mut obj = 0.5 * (w.iter().map(|v| v * v).sum::<f64>() + b * b);
        for (m, y) in [(&s.pos, 1.0), (&s.neg, -1.0)] {
            for z in m.chunks_exact(2) {
                let xi = (1.0 - y * (w[0] * z[0] + w[1] * z[1] + b)).max(0.0);
                obj += p.c
                    * match p.loss {
                        SvmLoss::Hinge => xi,
                        SvmLoss::SquaredHinge => xi * xi,
                    };
            }
        }
        obj
    }

    #[test]
    fn two_symmetric_points_give_the_hard_margin_solution() {
        // z = +1 (positive), z = −1 (negative) on feature 0: min ½(w² + b²)
        // s.t. w + b ≥ 1, w − b ≥ 1 gives w = 1, b = 0 (α = ½ each ≤ C).
        let s = sub(&[[1.0, 0.0]], &[[-1.0, 0.0]]);
        let p = LinearSvmParams {
            c: 10.0,
            tolerance: 1e-10,
            ..LinearSvmParams::default()
        };
        let (w, b) = train(&s, &p, &mut ChaCha8Rng::seed_from_u64(0));
        assert!(
            (w[0] - 1.0).abs() < 1e-9 && w[1].abs() < 1e-12 && b.abs() < 1e-9,
            "{w:?} {b}"
        );
    }

    #[test]
    fn converged_solution_is_primal_optimal_for_both_losses() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let mut draw = |c: f64| {
            use rand::Rng;
            [
                c + rng.random_range(-1.5..1.5),
                0.5 * c + rng.random_range(-1.5..1.5),
            ]
        };
        let pos: Vec<[f64; 2]> = (0..40).map(|_| draw(1.0)).collect();
        let neg: Vec<[f64; 2]> = (0..40).map(|_| draw(-1.0)).collect();
        let s = sub(&pos, &neg);
        for loss in [SvmLoss::Hinge, SvmLoss::SquaredHinge] {
            let p = LinearSvmParams {
                c: 0.7,
                loss,
                tolerance: 1e-9,
                max_iter: 100_000,
            };
            let (w, b) = train(&s, &p, &mut ChaCha8Rng::seed_from_u64(1));
            let f0 = primal(&s, &w, b, &p);
            // No small move of (w, b) lowers the (convex) primal.
            for dir in [
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [0.0, 0.0, 1.0],
                [1.0, -1.0, 0.5],
            ] {
                for h in [1e-4, -1e-4] {
                    let w2 = [w[0] + h * dir[0], w[1] + h * dir[1]];
                    let f1 = primal(&s, &w2, b + h * dir[2], &p);
                    assert!(f1 >= f0 - 1e-9 * f0.abs().max(1.0), "{loss:?}: {f1} < {f0}");
                }
            }
            // It separates the two blobs mostly.
            let test = fit(&s, vec![0, 1], &p, &mut ChaCha8Rng::seed_from_u64(1));
            let wrong = s
                .pos
                .chunks_exact(2)
                .filter(|z| test.bit_restricted(z))
                .count()
                + s.neg
                    .chunks_exact(2)
                    .filter(|z| !test.bit_restricted(z))
                    .count();
            assert!(wrong < 20, "{loss:?}: {wrong} of 80 on the wrong side");
        }
    }
}
