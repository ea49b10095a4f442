//! Full-covariance Gaussian densities through a Cholesky factor (ALGORITHMS.md
//! §0: log-densities via Cholesky, covariance ridge `reg·I` with reg = 1e-6, A1).
//! Shared by the GMM classifier, GMM-EM and MRF-EM.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::error::{DspError, check_len, invalid};
use terrain_math::check::check_finite;

/// The covariance ridge of ALGORITHMS.md A1 (sklearn's `reg_covar` default).
pub const DEFAULT_RIDGE: f64 = 1e-6;

/// A d-dimensional Gaussian N(μ, Σ) stored as μ and the lower Cholesky factor L
/// of Σ (Σ = L·Lᵀ), so that `log_pdf` is one triangular solve.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gaussian {
    /// Mean μ, length d.
    pub mean: Vec<f64>,
    /// Lower-triangular Cholesky factor of Σ, row-major d×d (upper part zero).
    pub chol: Vec<f64>,
    /// `−½·d·ln(2π) − Σ ln L_ii`, cached.
    pub log_norm: f64,
}

impl Gaussian {
    /// From a mean and a row-major covariance; `ridge·I` is added before the
    /// factorisation. Fails (naming the dimension and ridge) if Σ + ridge·I is
    /// not positive definite.
    pub fn new(mean: Vec<f64>, cov: &[f64], ridge: f64) -> Result<Self, DspError> {
        let d = mean.len();
        if d == 0 {
            return Err(invalid("mean", "[]", "at least one dimension"));
        }
        check_len("covariance", cov.len(), d * d)?;
        if !(ridge.is_finite() && ridge >= 0.0) {
            return Err(invalid("ridge", ridge, "must be finite and ≥ 0"));
        }
        check_finite("mean", &mean, 1)?;
        check_finite("covariance", cov, d)?;
        let mut m = DMatrix::from_row_slice(d, d, cov);
        for i in 0..d {
            m[(i, i)] += ridge;
        }
        // Symmetrise: accumulated covariances differ in the last bits.
        let m = (&m + m.transpose()) * 0.5;
        let l = m
            .cholesky()
            .ok_or_else(|| {
                invalid(
                    "covariance",
                    format!("{d}×{d} with ridge {ridge}"),
                    "is not positive definite",
                )
            })?
            .l();
        let mut chol = vec![0.0; d * d];
        let mut log_det_half = 0.0;
        for i in 0..d {
            for j in 0..=i {
                chol[i * d + j] = l[(i, j)];
            }
            log_det_half += l[(i, i)].ln();
        }
        let log_norm = -0.5 * d as f64 * (2.0 * std::f64::consts::PI).ln() - log_det_half;
        Ok(Gaussian {
            mean,
            chol,
            log_norm,
        })
    }

    /// Weighted ML fit: μ = Σw x / Σw, Σ = Σw (x−μ)(x−μ)ᵀ / Σw, plus the ridge.
    /// `x` is row-major `n × d`; `weights` has n non-negative entries with a
    /// positive sum.
    pub fn fit_weighted(
        x: &[f64],
        d: usize,
        weights: &[f64],
        ridge: f64,
    ) -> Result<Self, DspError> {
        if d == 0 {
            return Err(invalid("d", 0, "at least one dimension"));
        }
        check_len("data", x.len(), weights.len() * d)?;
        let total: f64 = weights.iter().sum();
        if !(total.is_finite() && total > 0.0) || weights.iter().any(|w| *w < 0.0) {
            return Err(invalid(
                "weights",
                total,
                "must be ≥ 0 with a positive finite sum",
            ));
        }
        let mut mean = vec![0.0; d];
        for (row, w) in x.chunks_exact(d).zip(weights) {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += w * v;
            }
        }
        mean.iter_mut().for_each(|m| *m /= total);
        let mut cov = vec![0.0; d * d];
        let mut c = vec![0.0; d];
        for (row, &w) in x.chunks_exact(d).zip(weights) {
            if w == 0.0 {
                continue;
            }
            for ((ci, v), m) in c.iter_mut().zip(row).zip(&mean) {
                *ci = v - m;
            }
            for i in 0..d {
                let wi = w * c[i];
                for j in 0..=i {
                    cov[i * d + j] += wi * c[j];
                }
            }
        }
        for i in 0..d {
            for j in 0..=i {
                let v = cov[i * d + j] / total;
                cov[i * d + j] = v;
                cov[j * d + i] = v;
            }
        }
        Gaussian::new(mean, &cov, ridge)
    }

    /// Dimension d.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// The covariance Σ = L·Lᵀ (ridge included), row-major.
    pub fn covariance(&self) -> Vec<f64> {
        let d = self.dim();
        let mut s = vec![0.0; d * d];
        for i in 0..d {
            for j in 0..d {
                s[i * d + j] = (0..=i.min(j))
                    .map(|k| self.chol[i * d + k] * self.chol[j * d + k])
                    .sum();
            }
        }
        s
    }

    /// Checks a deserialised Gaussian: shapes, finite values, positive diagonal.
    pub fn validate(&self) -> Result<(), DspError> {
        let d = self.dim();
        check_len("Cholesky factor", self.chol.len(), d * d)?;
        if !self.log_norm.is_finite() || self.mean.iter().chain(&self.chol).any(|v| !v.is_finite())
        {
            return Err(invalid(
                "gaussian",
                "non-finite value",
                "all values must be finite",
            ));
        }
        if (0..d).any(|i| self.chol[i * d + i] <= 0.0) {
            return Err(invalid(
                "gaussian",
                "Cholesky diagonal ≤ 0",
                "must be positive",
            ));
        }
        Ok(())
    }

    /// `ln N(x; μ, Σ)`, using `scratch` (length ≥ d). No allocation.
    ///
    /// # Panics
    /// If `x` or `scratch` is shorter than d (a caller bug).
    #[inline]
    pub fn log_pdf(&self, x: &[f64], scratch: &mut [f64]) -> f64 {
        let d = self.dim();
        let z = &mut scratch[..d];
        // Forward substitution L z = x − μ; then the Mahalanobis term is ‖z‖².
        let mut maha = 0.0;
        for i in 0..d {
            let row = &self.chol[i * d..i * d + i];
            let s: f64 = row.iter().zip(&z[..i]).map(|(l, zj)| l * zj).sum();
            let zi = (x[i] - self.mean[i] - s) / self.chol[i * d + i];
            z[i] = zi;
            maha += zi * zi;
        }
        self.log_norm - 0.5 * maha
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_closed_form_in_2d() {
        let cov = [2.0, 0.6, 0.6, 1.0];
        let g = Gaussian::new(vec![1.0, -1.0], &cov, 0.0).unwrap();
        let x = [0.3, 0.4];
        let det: f64 = 2.0 * 1.0 - 0.36;
        let inv = [1.0 / det, -0.6 / det, -0.6 / det, 2.0 / det];
        let dx = [x[0] - 1.0, x[1] + 1.0];
        let maha =
            dx[0] * (inv[0] * dx[0] + inv[1] * dx[1]) + dx[1] * (inv[2] * dx[0] + inv[3] * dx[1]);
        let want = -(2.0 * std::f64::consts::PI).ln() - 0.5 * det.ln() - 0.5 * maha;
        let mut s = [0.0; 2];
        assert!((g.log_pdf(&x, &mut s) - want).abs() < 1e-14);
        let back = g.covariance();
        for (a, b) in back.iter().zip(cov) {
            assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn weighted_fit_is_the_ml_estimate_plus_ridge() {
        let x = [0.0, 0.0, 2.0, 0.0, 0.0, 4.0, 100.0, 100.0];
        let g = Gaussian::fit_weighted(&x, 2, &[1.0, 1.0, 2.0, 0.0], 1e-6).unwrap();
        assert_eq!(g.mean, vec![0.5, 2.0]);
        let c = g.covariance();
        // var x: (0.25 + 2.25 + 2·0.25)/4 = 0.75; var y: (4+4+2·4)/4 = 4; cov: (1 − 3 − 2)/4 = −1.
        let want = [0.75 + 1e-6, -1.0, -1.0, 4.0 + 1e-6];
        for (a, b) in c.iter().zip(want) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn singular_and_bad_inputs_are_errors() {
        assert!(Gaussian::new(vec![0.0, 0.0], &[1.0, 1.0, 1.0, 1.0], 0.0).is_err());
        assert!(Gaussian::new(vec![0.0, 0.0], &[1.0, 1.0, 1.0, 1.0], 1e-6).is_ok());
        assert!(Gaussian::new(vec![], &[], 0.0).is_err());
        assert!(Gaussian::new(vec![0.0], &[f64::NAN], 0.0).is_err());
        assert!(Gaussian::new(vec![0.0], &[1.0], -1.0).is_err());
        assert!(Gaussian::fit_weighted(&[1.0, 2.0], 1, &[0.0, 0.0], 0.0).is_err());
        assert!(Gaussian::fit_weighted(&[1.0, 2.0], 1, &[1.0, -1.0], 0.0).is_err());
    }
}
