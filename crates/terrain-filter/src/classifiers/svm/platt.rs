//! Platt's sigmoid `P(positive | f) = 1/(1 + exp(A·f + B))`, fitted the
//! LIBSVM / Lin–Lin–Weng (2007) way (ALGORITHMS.md §2.1, E6): regularised
//! targets t₊ = (N₊+1)/(N₊+2), t₋ = 1/(N₋+2); start A = 0,
//! B = ln((N₋+1)/(N₊+1)); Newton steps on the cross-entropy with H + 1e-12·I and
//! Armijo backtracking (c = 1e-4, halving, minimum step 1e-10); stop when both
//! gradient components are below 1e-5 or after 100 iterations. Every
//! `log(1 + exp(·))` and every probability uses the branch-stable form.

use serde::{Deserialize, Serialize};

use terrain_math::CheckError;

use crate::error::{ClassifierError, check_finite, check_len};

const MAX_ITER: usize = 100;
const MIN_STEP: f64 = 1e-10;
const HESSIAN_RIDGE: f64 = 1e-12;
const GRADIENT_TOL: f64 = 1e-5;
const ARMIJO: f64 = 1e-4;

/// A fitted sigmoid `P(positive | f) = 1/(1 + exp(A·f + B))`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlattSigmoid {
    /// Slope A (negative when larger decision values mean "positive").
    pub a: f64,
    /// Offset B.
    pub b: f64,
}

/// How the Newton iteration of [`PlattSigmoid::fit`] ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlattReport {
    /// Newton iterations taken.
    pub iterations: usize,
    /// Both gradient components fell below 1e-5.
    pub converged: bool,
    /// The backtracking went below the minimum step (LIBSVM keeps the last
    /// iterate, and so do we).
    pub line_search_failed: bool,
}

/// The per-sample loss −[t ln p + (1 − t) ln(1 − p)], p = 1/(1 + e^z),
/// z = A·f + B, without overflow: `t·z + ln(1 + e^{−z})` if z ≥ 0, else
/// `(t − 1)·z + ln(1 + e^{z})`.
#[inline]
fn loss(t: f64, z: f64) -> f64 {
    if z >= 0.0 {
        t * z + (-z).exp().ln_1p()
    } else {
        (t - 1.0) * z + z.exp().ln_1p()
    }
}

/// (p, 1 − p) with p = 1/(1 + e^z), without overflow.
#[inline]
fn prob_pair(z: f64) -> (f64, f64) {
    if z >= 0.0 {
        let e = (-z).exp();
        (e / (1.0 + e), 1.0 / (1.0 + e))
    } else {
        let e = z.exp();
        (1.0 / (1.0 + e), e / (1.0 + e))
    }
}

impl PlattSigmoid {
    /// The objective Σ_i [t_i·z_i + ln(1 + e^{−z_i})], z_i = A f_i + B, with the
    /// regularised targets of `positive` (what [`PlattSigmoid::fit`] minimises).
    ///
    /// # Panics
    /// If the slices differ in length (a caller bug).
    pub fn objective(&self, dec: &[f64], positive: &[bool]) -> f64 {
        assert_eq!(dec.len(), positive.len(), "one label per decision value");
        let (hi, lo) = targets(positive);
        dec.iter()
            .zip(positive)
            .map(|(&f, &p)| loss(if p { hi } else { lo }, self.a * f + self.b))
            .sum()
    }

    /// Fits A and B to decision values `dec` with labels `positive`.
    ///
    /// Errors: different lengths, no values, or a non-finite decision value.
    /// Reaching the iteration limit or a failed line search is not an error
    /// (LIBSVM keeps the last iterate); the report says which happened.
    pub fn fit(dec: &[f64], positive: &[bool]) -> Result<(Self, PlattReport), ClassifierError> {
        check_len("Platt labels", positive.len(), dec.len())?;
        if dec.is_empty() {
            return Err(CheckError::Length {
                what: "Platt decision values",
                got: 0,
                expected: 1,
            }
            .into());
        }
        check_finite("Platt decision values", dec, 1)?;
        let n_pos = positive.iter().filter(|&&p| p).count() as f64;
        let n_neg = dec.len() as f64 - n_pos;
        let (hi, lo) = targets(positive);
        let mut s = PlattSigmoid {
            a: 0.0,
            b: ((n_neg + 1.0) / (n_pos + 1.0)).ln(),
        };
        let mut fval = s.objective(dec, positive);
        let mut report = PlattReport {
            iterations: 0,
            converged: false,
            line_search_failed: false,
        };
        while report.iterations < MAX_ITER {
            let (mut h11, mut h22, mut h21) = (HESSIAN_RIDGE, HESSIAN_RIDGE, 0.0);
            let (mut g1, mut g2) = (0.0, 0.0);
            for (&f, &p) in dec.iter().zip(positive) {
                let t = if p { hi } else { lo };
                let (pr, q) = prob_pair(s.a * f + s.b);
                let d2 = pr * q;
                h11 += f * f * d2;
                h22 += d2;
                h21 += f * d2;
                let d1 = t - pr;
                g1 += f * d1;
                g2 += d1;
            }
            if g1.abs() < GRADIENT_TOL && g2.abs() < GRADIENT_TOL {
                report.converged = true;
                break;
            }
            let det = h11 * h22 - h21 * h21;
            let da = -(h22 * g1 - h21 * g2) / det;
            let db = -(-h21 * g1 + h11 * g2) / det;
            let gd = g1 * da + g2 * db;
            let mut step = 1.0;
            while step >= MIN_STEP {
                let cand = PlattSigmoid {
                    a: s.a + step * da,
                    b: s.b + step * db,
                };
                let f_new = cand.objective(dec, positive);
                if f_new < fval + ARMIJO * step * gd {
                    s = cand;
                    fval = f_new;
                    break;
                }
                step /= 2.0;
            }
            report.iterations += 1;
            if step < MIN_STEP {
                report.line_search_failed = true;
                break;
            }
        }
        Ok((s, report))
    }

    /// P(positive | f) = 1/(1 + exp(A f + B)), branch-stable.
    #[inline]
    pub fn probability(&self, f: f64) -> f64 {
        prob_pair(self.a * f + self.b).0
    }
}

/// (t₊, t₋) = ((N₊+1)/(N₊+2), 1/(N₋+2)).
fn targets(positive: &[bool]) -> (f64, f64) {
    let n_pos = positive.iter().filter(|&&p| p).count() as f64;
    let n_neg = positive.len() as f64 - n_pos;
    ((n_pos + 1.0) / (n_pos + 2.0), 1.0 / (n_neg + 2.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stable_forms_agree_with_the_naive_ones() {
        // (The naive forms lose accuracy beyond |z| ≈ 5.)
        for z in [-5.0, -2.0, -1e-3, 0.0, 1e-3, 2.0, 5.0] {
            let p = 1.0 / (1.0 + f64::exp(z));
            let (a, b) = prob_pair(z);
            assert!((a - p).abs() < 1e-15 && (a + b - 1.0).abs() < 1e-15);
            for t in [0.01, 0.5, 0.99] {
                let naive = -(t * p.ln() + (1.0 - t) * (1.0 - p).ln());
                assert!(
                    (loss(t, z) - naive).abs() < 1e-9 * naive.max(1.0),
                    "{z} {t}"
                );
            }
        }
        // No overflow where the naive form has one.
        assert!((loss(0.25, 800.0) - 200.0).abs() < 1e-12);
        assert!((loss(0.25, -800.0) - 600.0).abs() < 1e-12);
        assert_eq!(PlattSigmoid { a: 1.0, b: 0.0 }.probability(-800.0), 1.0);
    }

    #[test]
    fn fit_reaches_a_stationary_point_and_orders_probabilities() {
        // Positive examples have larger decision values.
        let dec: Vec<f64> = (0..40).map(|i| (i as f64 - 20.0) / 7.0).collect();
        let positive: Vec<bool> = (0..40)
            .map(|i| (i * 37 % 40) as f64 > 40.0 - i as f64)
            .collect();
        let (s, report) = PlattSigmoid::fit(&dec, &positive).unwrap();
        assert!(report.converged, "{report:?}");
        assert!(s.a < 0.0);
        assert!(s.probability(3.0) > s.probability(-3.0));
        // Small perturbations do not decrease the objective.
        let f0 = s.objective(&dec, &positive);
        for (da, db) in [(1e-4, 0.0), (-1e-4, 0.0), (0.0, 1e-4), (0.0, -1e-4)] {
            let t = PlattSigmoid {
                a: s.a + da,
                b: s.b + db,
            };
            assert!(t.objective(&dec, &positive) >= f0 - 1e-12);
        }
    }

    #[test]
    fn separable_data_stays_finite_and_bad_inputs_are_rejected() {
        let dec = [-3.0, -2.0, -1.0, 1.0, 2.0, 3.0];
        let positive = [false, false, false, true, true, true];
        let (s, _) = PlattSigmoid::fit(&dec, &positive).unwrap();
        assert!(s.a.is_finite() && s.b.is_finite());
        assert!(PlattSigmoid::fit(&dec, &positive[..5]).is_err());
        assert!(PlattSigmoid::fit(&[], &[]).is_err());
        assert!(matches!(
            PlattSigmoid::fit(&[0.0, f64::NAN], &[true, false]),
            Err(ClassifierError::Check(CheckError::NonFinite {
                index: 1,
                ..
            }))
        ));
    }
}
