//! Probabilistic neural network (ALGORITHMS.md §2.4, dissertation §5.2.3).
//!
//! Every training and test vector is L2-normalised after z-scoring (A16). The
//! pattern unit of training row l gives `f_l = exp((net_l − 1)/σ²)` with
//! `net_l = ŵ_l·x̂`; the class sums `s_c = Σ_{l∈c} f_l` are divided by the
//! class sizes n_c, and `p(c = j | x) = (s_j/n_j) / Σ_c (s_c/n_c)`.
//!
//! Everything is evaluated in log-sum-exp form, since `exp` underflows for every
//! row at σ = 1e-3:
//! `ln(s_c/n_c) = m_c + ln Σ_{l∈c} exp(g_l − m_c) − ln n_c` with
//! `g_l = (net_l − 1)/σ²` and `m_c = max_{l∈c} g_l`, then normalised by
//! [`log_normalize`](terrain_dsp::log_space::log_normalize).
//!
//! For unit vectors `net − 1 = −‖ŵ − x̂‖²/2`, and `g_l` is computed from the
//! squared distance: `1 − net` cancels catastrophically for the nearest rows,
//! which are exactly the ones that matter at small σ (an absolute error of 1e-16
//! in `net` becomes 1e-10 in `g` at σ = 1e-3). A row that is exactly zero after
//! z-scoring has no direction and stays the zero vector; for it the two forms
//! differ (`−1/σ²` against `−‖ŵ‖²/(2σ²)`), and the distance form is used.
//!
//! No randomness: the seed of [`Fit::fit`] is ignored.

use serde::{Deserialize, Serialize};

use crate::classifier::{
    ClassifierResult, Fit, PosteriorClassifier, TrainingSet, check_input, posterior_from_log_scores,
};
use terrain_math::CheckError;

use crate::error::{ClassifierError, check_finite, invalid};

/// Hyper-parameters of the PNN.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PnnParams {
    /// Kernel width σ on the unit sphere (default 0.1; the §5.4.1 grid is
    /// 10^linspace(−3, 2, 64), see [`PnnParams::grid`]). Finite and > 0.
    pub sigma: f64,
}

impl Default for PnnParams {
    fn default() -> Self {
        PnnParams { sigma: 0.1 }
    }
}

impl PnnParams {
    /// The §5.4.1 grid: σ = 10^(−3 + 5·i/63), i = 0..64.
    pub fn grid() -> Vec<PnnParams> {
        (0..64)
            .map(|i| PnnParams {
                sigma: 10f64.powf(-3.0 + 5.0 * i as f64 / 63.0),
            })
            .collect()
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        if !(self.sigma.is_finite() && self.sigma > 0.0) {
            return Err(invalid("sigma", self.sigma, "must be finite and > 0"));
        }
        // 1/σ² must be finite for the log-domain scores.
        if !(1.0 / (self.sigma * self.sigma)).is_finite() {
            return Err(invalid("sigma", self.sigma, "1/σ² overflows"));
        }
        Ok(())
    }
}

/// A fitted PNN: the L2-normalised training rows grouped by class. Serialisable;
/// [`PnnClassifier::validate`] checks a deserialised one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PnnClassifier {
    /// The parameters it was fitted with.
    pub params: PnnParams,
    /// Feature dimension d.
    pub dim: usize,
    /// Normalised training rows, row-major, class 0's rows first (each class in
    /// training order).
    pub rows: Vec<f64>,
    /// Class c owns rows `class_start[c]..class_start[c + 1]`; k + 1 entries,
    /// starting at 0, strictly increasing (no empty class).
    pub class_start: Vec<usize>,
}

/// Scales `v` to unit L2 norm in place; the zero vector stays zero.
fn l2_normalise(v: &mut [f64]) {
    let norm = v.iter().map(|a| a * a).sum::<f64>().sqrt();
    if norm > 0.0 {
        v.iter_mut().for_each(|a| *a /= norm);
    }
}

impl PnnClassifier {
    /// Checks a deserialised model: valid parameters, d ≥ 1, at least 2 classes,
    /// class boundaries from 0 to n, strictly increasing, finite rows.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        self.params.validate()?;
        if self.dim == 0 {
            return Err(invalid("dim", 0, "at least one feature"));
        }
        if self.class_start.len() < 3 {
            return Err(invalid(
                "class_start",
                self.class_start.len(),
                "needs k + 1 ≥ 3 entries",
            ));
        }
        if !self.rows.len().is_multiple_of(self.dim) {
            return Err(CheckError::Length {
                what: "PNN rows",
                got: self.rows.len(),
                expected: self.rows.len() / self.dim * self.dim,
            }
            .into());
        }
        let n = self.rows.len() / self.dim;
        if self.class_start[0] != 0
            || self.class_start.last() != Some(&n)
            || self.class_start.windows(2).any(|w| w[0] >= w[1])
        {
            return Err(invalid(
                "class_start",
                format!("{:?} for {n} rows", self.class_start),
                "must run from 0 to n, strictly increasing",
            ));
        }
        check_finite("PNN rows", &self.rows, self.dim)?;
        Ok(())
    }

    fn max_class_size(&self) -> usize {
        self.class_start
            .windows(2)
            .map(|w| w[1] - w[0])
            .max()
            .unwrap_or(0)
    }
}

impl Fit for PnnClassifier {
    type Params = PnnParams;

    fn fit(data: &TrainingSet<'_>, params: &PnnParams, _seed: u64) -> ClassifierResult<Self> {
        params.validate()?;
        let (d, k) = (data.dim(), data.n_classes());
        let mut rows = Vec::with_capacity(data.x().len());
        let mut class_start = Vec::with_capacity(k + 1);
        for class in 0..k {
            class_start.push(rows.len() / d);
            for (i, _) in data
                .y()
                .iter()
                .enumerate()
                .filter(|(_, y)| **y as usize == class)
            {
                let at = rows.len();
                rows.extend_from_slice(data.row(i));
                l2_normalise(&mut rows[at..]);
            }
        }
        class_start.push(rows.len() / d);
        let m = PnnClassifier {
            params: *params,
            dim: d,
            rows,
            class_start,
        };
        m.validate()?;
        Ok(m)
    }
}

impl PosteriorClassifier for PnnClassifier {
    fn n_classes(&self) -> usize {
        self.class_start.len().saturating_sub(1)
    }

    fn dim(&self) -> usize {
        self.dim
    }

    /// d for the normalised query plus the largest class size for its scores.
    fn scratch_len(&self) -> usize {
        self.dim + self.max_class_size()
    }

    fn posterior(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) -> ClassifierResult<()> {
        check_input(self, x, scratch, out)?;
        let d = self.dim;
        let (q, g) = scratch.split_at_mut(d);
        q.copy_from_slice(x);
        l2_normalise(q);
        let scale = -0.5 / (self.params.sigma * self.params.sigma);
        for (c, o) in out.iter_mut().enumerate() {
            let (start, end) = (self.class_start[c], self.class_start[c + 1]);
            let g = &mut g[..end - start];
            let mut m = f64::NEG_INFINITY;
            for (gl, w) in g
                .iter_mut()
                .zip(self.rows[start * d..end * d].chunks_exact(d))
            {
                let mut s = 0.0;
                for (a, b) in w.iter().zip(q.iter()) {
                    let t = a - b;
                    s += t * t;
                }
                *gl = scale * s;
                m = m.max(*gl);
            }
            let sum: f64 = g.iter().map(|gl| (gl - m).exp()).sum();
            *o = m + sum.ln() - ((end - start) as f64).ln();
        }
        posterior_from_log_scores(out, "PNN posterior")
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    fn toy() -> (Vec<f64>, Vec<u32>) {
        let x = vec![
            1.0, 0.1, 0.9, -0.2, 2.0, 0.3, // class 0, pointing along +x
            0.1, 1.0, -0.3, 0.8, // class 1, along +y
            -1.0, -1.0, // class 2
        ];
        (x, vec![0, 0, 0, 1, 1, 2])
    }

    #[test]
    fn params_are_validated() {
        assert!(PnnParams::default().validate().is_ok());
        let grid = PnnParams::grid();
        assert_eq!(grid.len(), 64);
        assert!((grid[0].sigma - 1e-3).abs() < 1e-15 && (grid[63].sigma - 100.0).abs() < 1e-10);
        for sigma in [0.0, -1.0, f64::NAN, f64::INFINITY, 1e-200] {
            let e = PnnParams { sigma }.validate().unwrap_err();
            assert!(
                matches!(
                    e,
                    ClassifierError::Check(CheckError::InvalidParam { field: "sigma", .. })
                ),
                "{sigma}"
            );
        }
    }

    #[test]
    fn rows_are_normalised_and_grouped() {
        let (x, y) = toy();
        let t = TrainingSet::new(&x, 2, &y, &[0; 6], 3).unwrap();
        let m = PnnClassifier::fit(&t, &PnnParams::default(), 0).unwrap();
        assert_eq!(m.class_start, [0, 3, 5, 6]);
        for r in m.rows.chunks(2) {
            assert!((r[0].hypot(r[1]) - 1.0).abs() < 1e-15);
        }
        let mut s = vec![0.0; m.scratch_len()];
        let mut p = [0.0; 3];
        // Scale does not matter after normalisation.
        m.posterior(&[5.0, 0.2], &mut s, &mut p).unwrap();
        let mut p2 = [0.0; 3];
        m.posterior(&[0.5, 0.02], &mut s, &mut p2).unwrap();
        for (a, b) in p.iter().zip(p2) {
            assert!((a - b).abs() < 1e-14);
        }
        assert!(p[0] > 0.9 && (p.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        // The zero vector is equidistant from every unit row: uniform, up to
        // the rounding of ‖ŵ‖² = 1 (a few ulps) times 1/(2σ²) = 50.
        m.posterior(&[0.0, 0.0], &mut s, &mut p).unwrap();
        for v in p {
            assert!((v - 1.0 / 3.0).abs() < 1e-13);
        }
    }

    #[test]
    fn tiny_sigma_is_finite() {
        let (x, y) = toy();
        let t = TrainingSet::new(&x, 2, &y, &[0; 6], 3).unwrap();
        let m = PnnClassifier::fit(&t, &PnnParams { sigma: 1e-3 }, 0).unwrap();
        let mut s = vec![0.0; m.scratch_len()];
        let mut p = [0.0; 3];
        m.posterior(&[0.0, 1.0], &mut s, &mut p).unwrap();
        assert!(p.iter().all(|v| v.is_finite()));
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(p[1] > 0.999_999);
    }

    #[test]
    fn bad_inputs_and_models() {
        let (x, y) = toy();
        let t = TrainingSet::new(&x, 2, &y, &[0; 6], 3).unwrap();
        let m = PnnClassifier::fit(&t, &PnnParams::default(), 0).unwrap();
        let mut s = vec![0.0; m.scratch_len()];
        let mut p = [0.0; 3];
        assert!(m.posterior(&[f64::NAN, 0.0], &mut s, &mut p).is_err());
        assert!(m.posterior(&[0.0, 0.0], &mut s[..3], &mut p).is_err());
        let json = serde_json::to_string(&m).unwrap();
        let back: PnnClassifier = serde_json::from_str(&json).unwrap();
        back.validate().unwrap();
        assert_eq!(back, m);
        let mut bad = m.clone();
        bad.class_start = vec![0, 3, 3, 6];
        assert!(bad.validate().is_err());
        let mut bad = m.clone();
        bad.class_start = vec![0, 6];
        assert!(bad.validate().is_err());
        let mut bad = m.clone();
        bad.rows.pop();
        assert!(bad.validate().is_err());
        let mut bad = m.clone();
        bad.rows[1] = f64::NAN;
        assert!(bad.validate().is_err());
        let mut bad = m;
        bad.params.sigma = 0.0;
        assert!(bad.validate().is_err());
    }
}
