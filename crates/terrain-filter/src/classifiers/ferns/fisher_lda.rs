//! The Fisher-discriminant test (§5.3.1, "Fisher-LDA", the thesis's choice):
//! on the test's balanced subsample restricted to its `n_f` random features,
//! `w = (Σ₊ + Σ₋ + εI)⁻¹(μ₊ − μ₋)` with `ε = fisher_ridge · tr(Σ₊ + Σ₋)/n_f`
//! (A20), and the threshold of A21 ([`FisherThreshold`]). E16: Fisher maximises
//! between-class over within-class scatter, `(wᵀ(μ₊−μ₋))² / wᵀ(Σ₊+Σ₋)w`.
//!
//! Σ± are the ML (1/n) covariances; as both sides have n_P rows, 1/(n−1)
//! would only scale `w` (ε scales with the trace), which changes no bit.
//! Positives project high (`wᵀ(μ₊−μ₋) > 0`), so the bit
//! `wᵀz + b < 0` is 1 on the "rest" side.

use nalgebra::{DMatrix, DVector};

use super::params::FisherThreshold;
use super::test_bank::{LinearTest, Subsample, information_gain};
use crate::error::{ClassifierError, check_finite};

/// The Fisher direction `w` of a subsample and its two class means.
pub(super) struct Direction {
    pub(super) w: Vec<f64>,
    pub(super) mu_pos: Vec<f64>,
    pub(super) mu_neg: Vec<f64>,
}

fn mean_and_scatter(m: &[f64], p: usize, scatter: &mut DMatrix<f64>) -> Vec<f64> {
    let n = m.len() / p;
    let mut mu = vec![0.0; p];
    for z in m.chunks_exact(p) {
        for (a, v) in mu.iter_mut().zip(z) {
            *a += v;
        }
    }
    for a in &mut mu {
        *a /= n as f64;
    }
    for z in m.chunks_exact(p) {
        for i in 0..p {
            let di = z[i] - mu[i];
            for j in 0..=i {
                scatter[(i, j)] += di * (z[j] - mu[j]) / n as f64;
            }
        }
    }
    mu
}

/// Solves for the Fisher direction. `Ok(None)`: the pooled covariance is zero
/// (every subsample row equal within each class), no direction is defined.
pub(super) fn direction(sub: &Subsample, ridge: f64) -> Result<Option<Direction>, ClassifierError> {
    let p = sub.n_f;
    if p == 0 {
        return Ok(None);
    }
    let mut s = DMatrix::<f64>::zeros(p, p);
    let mu_pos = mean_and_scatter(&sub.pos, p, &mut s);
    let mu_neg = mean_and_scatter(&sub.neg, p, &mut s);
    let trace: f64 = (0..p).map(|i| s[(i, i)]).sum();
    if !(trace > 0.0 && trace.is_finite()) {
        return Ok(None);
    }
    let eps = ridge * trace / p as f64;
    for i in 0..p {
        s[(i, i)] += eps;
        for j in 0..i {
            s[(j, i)] = s[(i, j)];
        }
    }
    let diff = DVector::from_iterator(p, mu_pos.iter().zip(&mu_neg).map(|(a, b)| a - b));
    let chol = s.cholesky().ok_or_else(|| ClassifierError::Numerical {
        what: "Fisher discriminant Cholesky factorisation",
        detail: format!("Σ₊ + Σ₋ + εI is not positive definite (trace {trace:e}, ε {eps:e})"),
    })?;
    let w: Vec<f64> = chol.solve(&diff).iter().copied().collect();
    check_finite("Fisher discriminant direction", &w, 1)?;
    Ok(Some(Direction { w, mu_pos, mu_neg }))
}

/// The test on `features`. A subsample without spread gives the constant test
/// (`w = 0`, `b = 0`: bit always 0), which carries no information but is not an
/// error: it happens on a constant feature.
pub(super) fn fit(
    sub: &Subsample,
    features: Vec<u32>,
    ridge: f64,
    threshold: FisherThreshold,
) -> Result<LinearTest, ClassifierError> {
    let Some(dir) = direction(sub, ridge)? else {
        let n = features.len();
        return Ok(LinearTest {
            features,
            weights: vec![0.0; n],
            bias: 0.0,
        });
    };
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let midpoint = -(dot(&dir.w, &dir.mu_pos) + dot(&dir.w, &dir.mu_neg)) / 2.0;
    let bias = match threshold {
        FisherThreshold::ProjectedMidpoint => midpoint,
        FisherThreshold::MaxInformationGain => best_cut(sub, &dir.w).map_or(midpoint, |t| -t),
    };
    Ok(LinearTest {
        features,
        weights: dir.w,
        bias,
    })
}

/// The cut `t` of the projections `wᵀz` with the largest information gain for
/// the bit `wᵀz < t` (ties: the lowest cut), or `None` if all projections are
/// equal. `t` lies in `(a, b]` for consecutive distinct projections `a < b`.
fn best_cut(sub: &Subsample, w: &[f64]) -> Option<f64> {
    let p = sub.n_f;
    let proj = |z: &[f64]| z.iter().zip(w).map(|(a, b)| a * b).sum::<f64>();
    let mut v: Vec<(f64, bool)> = sub
        .pos
        .chunks_exact(p)
        .map(|z| (proj(z), true))
        .chain(sub.neg.chunks_exact(p).map(|z| (proj(z), false)))
        .collect();
    v.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let (n_pos, n_neg) = (sub.n_pos(), sub.n_neg());
    let (mut pos_ones, mut neg_ones) = (0, 0);
    let mut best: Option<(f64, usize)> = None;
    for (i, pair) in v.windows(2).enumerate() {
        if pair[0].1 {
            pos_ones += 1;
        } else {
            neg_ones += 1;
        }
        if pair[0].0 < pair[1].0 {
            let g = information_gain(pos_ones, n_pos, neg_ones, n_neg);
            if best.is_none_or(|(bg, _)| g > bg) {
                best = Some((g, i));
            }
        }
    }
    best.map(|(_, i)| {
        let (a, b) = (v[i].0, v[i + 1].0);
        let t = a / 2.0 + b / 2.0;
        if a < t && t <= b { t } else { b }
    })
}

#[cfg(test)]
mod tests {
    use serde_json::Value;

    use super::*;

    fn rows(v: &Value) -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .flat_map(|r| r.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()))
            .collect()
    }

    /// The fixture's 2-D case: numpy's `np.linalg.solve` on the same formula,
    /// and a closed-form 2×2 inverse here.
    #[test]
    fn fisher_direction_matches_numpy_and_the_closed_form_in_2d() {
        let fx: Value =
            serde_json::from_str(include_str!("../../../tests/fixtures/forest_fixtures.json"))
                .unwrap();
        let case = &fx["fisher_2d"];
        let sub = Subsample {
            n_f: 2,
            pos: rows(&case["pos"]),
            neg: rows(&case["neg"]),
        };
        let ridge = case["ridge"].as_f64().unwrap();
        let dir = direction(&sub, ridge).unwrap().unwrap();
        // Closed form: pooled ML covariance, ridge, explicit inverse.
        let mean = |m: &[f64]| {
            let n = (m.len() / 2) as f64;
            [
                m.iter().step_by(2).sum::<f64>() / n,
                m.iter().skip(1).step_by(2).sum::<f64>() / n,
            ]
        };
        let (mp, mn) = (mean(&sub.pos), mean(&sub.neg));
        let mut s = [[0.0; 2]; 2];
        for (m, mu) in [(&sub.pos, mp), (&sub.neg, mn)] {
            let n = (m.len() / 2) as f64;
            for z in m.chunks_exact(2) {
                for i in 0..2 {
                    for j in 0..2 {
                        s[i][j] += (z[i] - mu[i]) * (z[j] - mu[j]) / n;
                    }
                }
            }
        }
        let eps = ridge * (s[0][0] + s[1][1]) / 2.0;
        let (a, b, c, d) = (s[0][0] + eps, s[0][1], s[1][0], s[1][1] + eps);
        let det = a * d - b * c;
        let dm = [mp[0] - mn[0], mp[1] - mn[1]];
        let closed = [
            (d * dm[0] - b * dm[1]) / det,
            (-c * dm[0] + a * dm[1]) / det,
        ];
        let numpy: Vec<f64> = case["w"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        // Means and scatters are sums of n = 30 terms per side (relative error
        // ≲ n·ε, summed in a different order by numpy), and the solve amplifies
        // that by the condition number κ (recorded in the fixture, ≈ 1.5).
        let kappa = case["condition_number"].as_f64().unwrap();
        let n = sub.n_pos() as f64;
        let tol = 2.0 * n * kappa * f64::EPSILON;
        let norm = closed[0].hypot(closed[1]);
        for i in 0..2 {
            assert!(
                (dir.w[i] - closed[i]).abs() <= tol * norm,
                "{:?} {closed:?}",
                dir.w
            );
            assert!(
                (dir.w[i] - numpy[i]).abs() <= tol * norm,
                "{:?} {numpy:?}",
                dir.w
            );
        }
        let test = fit(&sub, vec![0, 1], ridge, FisherThreshold::ProjectedMidpoint).unwrap();
        let b = case["b"].as_f64().unwrap();
        assert!(
            (test.bias - b).abs() <= tol * (1.0 + b.abs()),
            "{} {b}",
            test.bias
        );
        // The classes overlap; still most positives fall on the 0 side and most
        // negatives on the 1 side.
        let ones = |m: &[f64]| m.chunks_exact(2).filter(|z| test.bit_restricted(z)).count();
        let (p1, n1) = (ones(&sub.pos), ones(&sub.neg));
        assert!(2 * p1 < sub.n_pos() && 2 * n1 > sub.n_neg(), "{p1} {n1}");
    }

    #[test]
    fn information_gain_cut_separates_and_constant_data_gives_a_constant_test() {
        let sub = Subsample {
            n_f: 1,
            pos: vec![2.0, 3.0, 4.0],
            neg: vec![-1.0, 0.0, 1.0],
        };
        let t = fit(&sub, vec![0], 1e-6, FisherThreshold::MaxInformationGain).unwrap();
        assert!(t.weights[0] > 0.0);
        assert!(sub.pos.iter().all(|z| !t.bit_restricted(&[*z])));
        assert!(sub.neg.iter().all(|z| t.bit_restricted(&[*z])));
        let flat = Subsample {
            n_f: 2,
            pos: vec![1.0, 2.0, 1.0, 2.0],
            neg: vec![1.0, 2.0, 1.0, 2.0],
        };
        let t = fit(&flat, vec![3, 5], 1e-6, FisherThreshold::ProjectedMidpoint).unwrap();
        assert_eq!((t.weights.as_slice(), t.bias), ([0.0, 0.0].as_slice(), 0.0));
        assert!(!t.bit_restricted(&[1.0, 2.0]));
    }

    #[test]
    fn a_single_informative_feature_with_a_constant_one_still_solves() {
        // Feature 1 is constant: Σ is singular, the ridge makes it definite.
        let sub = Subsample {
            n_f: 2,
            pos: vec![1.0, 5.0, 2.0, 5.0, 3.0, 5.0],
            neg: vec![-1.0, 5.0, -2.0, 5.0, -3.0, 5.0],
        };
        let dir = direction(&sub, 1e-6).unwrap().unwrap();
        assert!(dir.w[0] > 0.0 && dir.w[1] == 0.0, "{:?}", dir.w);
    }
}
