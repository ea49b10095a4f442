//! Principal component analysis (ALGORITHMS.md §1.8, A11, E5).
//!
//! Fitted on z-scored data: the eigenvectors of `C = (1/n)Σ(x−μ)(x−μ)ᵀ` (the
//! same as under 1/(n−1)), sorted by descending eigenvalue, the top m kept; the
//! output is `(x − μ)·E`. A11: each eigenvector's sign is fixed so that its entry
//! of largest magnitude is positive (the first such entry on a tie), which makes
//! results reproducible across eigen-solvers.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};

use crate::error::{DspError, check_len, invalid};
use crate::zscore::check_matrix;
use terrain_math::CheckError;
use terrain_math::check::check_finite;

/// A fitted PCA projection. Serialisable; [`Pca::validate`] checks a deserialised one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pca {
    /// Mean of the fitted data (≈ 0 on z-scored data), length d.
    pub mean: Vec<f64>,
    /// The m components, row-major `m × d`: row i is eigenvector i.
    pub components: Vec<f64>,
    /// Their eigenvalues (variances under 1/n), descending, length m.
    pub eigenvalues: Vec<f64>,
}

impl Pca {
    /// Fits the top `m` components (1 ≤ m ≤ d) of a row-major `n × d` matrix
    /// with at least 2 finite rows.
    pub fn fit(data: &[f64], n_cols: usize, m: usize) -> Result<Self, DspError> {
        let n = check_matrix("PCA", data, n_cols, 2)?;
        if m == 0 || m > n_cols {
            return Err(invalid(
                "components",
                m,
                "must be between 1 and the number of columns",
            ));
        }
        let d = n_cols;
        let mut mean = vec![0.0; d];
        for row in data.chunks_exact(d) {
            for (a, v) in mean.iter_mut().zip(row) {
                *a += v;
            }
        }
        for a in &mut mean {
            *a /= n as f64;
        }
        let mut cov = DMatrix::<f64>::zeros(d, d);
        let mut centred = vec![0.0; d];
        for row in data.chunks_exact(d) {
            for ((c, v), a) in centred.iter_mut().zip(row).zip(&mean) {
                *c = v - a;
            }
            for i in 0..d {
                for j in i..d {
                    cov[(i, j)] += centred[i] * centred[j];
                }
            }
        }
        for i in 0..d {
            for j in i..d {
                let v = cov[(i, j)] / n as f64;
                cov[(i, j)] = v;
                cov[(j, i)] = v;
            }
        }
        let eig = cov.symmetric_eigen();
        let mut order: Vec<usize> = (0..d).collect();
        // Descending eigenvalue; equal ones keep their index order (A2).
        order.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
        let mut components = Vec::with_capacity(m * d);
        let mut eigenvalues = Vec::with_capacity(m);
        for &k in order.iter().take(m) {
            let v = eig.eigenvectors.column(k);
            let mut big = 0;
            for i in 1..d {
                if v[i].abs() > v[big].abs() {
                    big = i;
                }
            }
            let sign = if v[big] < 0.0 { -1.0 } else { 1.0 };
            components.extend(v.iter().map(|x| sign * x));
            eigenvalues.push(eig.eigenvalues[k]);
        }
        Ok(Pca {
            mean,
            components,
            eigenvalues,
        })
    }

    /// Input dimension d.
    pub fn input_dim(&self) -> usize {
        self.mean.len()
    }

    /// Output dimension m.
    pub fn output_dim(&self) -> usize {
        self.eigenvalues.len()
    }

    /// Checks a deserialised projection: consistent shapes, finite values.
    pub fn validate(&self) -> Result<(), DspError> {
        check_len(
            "PCA components",
            self.components.len(),
            self.input_dim() * self.output_dim(),
        )?;
        if self.output_dim() == 0 {
            return Err(invalid("components", 0, "at least one component"));
        }
        check_finite("PCA mean", &self.mean, 1)?;
        check_finite("PCA components", &self.components, self.input_dim())?;
        check_finite("PCA eigenvalues", &self.eigenvalues, 1)?;
        Ok(())
    }

    /// Projects one row into `out` (length m). No allocation.
    pub fn transform_row(&self, row: &[f64], out: &mut [f64]) -> Result<(), DspError> {
        check_len("row", row.len(), self.input_dim())?;
        check_len("PCA output", out.len(), self.output_dim())?;
        let d = self.input_dim();
        for (o, e) in out.iter_mut().zip(self.components.chunks_exact(d)) {
            *o = row
                .iter()
                .zip(&self.mean)
                .zip(e)
                .map(|((x, m), w)| (x - m) * w)
                .sum();
        }
        Ok(())
    }

    /// Projects every row of a row-major `n × d` matrix into a new `n × m` matrix.
    pub fn transform(&self, data: &[f64]) -> Result<Vec<f64>, DspError> {
        let d = self.input_dim();
        if d == 0 || !data.len().is_multiple_of(d) {
            return Err(CheckError::Length {
                what: "matrix",
                got: data.len(),
                expected: d * (data.len() / d.max(1)),
            }
            .into());
        }
        let m = self.output_dim();
        let mut out = vec![0.0; data.len() / d * m];
        for (row, o) in data.chunks_exact(d).zip(out.chunks_exact_mut(m)) {
            self.transform_row(row, o)?;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_the_principal_axis_with_a_fixed_sign() {
        // Points along (1, -2)/√5 with small orthogonal noise.
        let mut data = vec![];
        for i in 0..40 {
            let t = i as f64 - 20.0;
            let noise = if i % 2 == 0 { 0.1 } else { -0.1 };
            data.extend([t + 2.0 * noise, -2.0 * t + noise]);
        }
        let pca = Pca::fit(&data, 2, 2).unwrap();
        let e0 = &pca.components[0..2];
        let s5 = 5f64.sqrt();
        // Largest |entry| is the second one and it must be positive.
        // The alternating noise is slightly correlated with t, so the axis is
        // close to, not exactly, (-1, 2)/√5.
        assert!((e0[0] + 1.0 / s5).abs() < 1e-3 && (e0[1] - 2.0 / s5).abs() < 1e-3);
        assert!((e0[0].hypot(e0[1]) - 1.0).abs() < 1e-12);
        assert!(pca.eigenvalues[0] > pca.eigenvalues[1]);
        let y = pca.transform(&data).unwrap();
        // Projected columns are uncorrelated and carry the eigenvalues as variances.
        let n = 40.0;
        let var0: f64 = y.chunks(2).map(|r| r[0] * r[0]).sum::<f64>() / n;
        let cross: f64 = y.chunks(2).map(|r| r[0] * r[1]).sum::<f64>() / n;
        assert!((var0 - pca.eigenvalues[0]).abs() < 1e-9 * var0);
        assert!(cross.abs() < 1e-9);
    }

    #[test]
    fn bad_input() {
        assert!(Pca::fit(&[1.0, 2.0, 3.0, 4.0], 2, 0).is_err());
        assert!(Pca::fit(&[1.0, 2.0, 3.0, 4.0], 2, 3).is_err());
        assert!(Pca::fit(&[1.0, 2.0], 2, 1).is_err());
        assert!(Pca::fit(&[1.0, 2.0, f64::NAN, 4.0], 2, 1).is_err());
        let p = Pca::fit(&[1.0, 2.0, 3.0, 5.0, 0.0, 1.0], 2, 1).unwrap();
        assert!(p.transform_row(&[1.0], &mut [0.0]).is_err());
        assert!(p.transform_row(&[1.0, 2.0], &mut [0.0; 2]).is_err());
        let mut bad = p.clone();
        bad.components.pop();
        assert!(bad.validate().is_err());
        let mut bad = p;
        bad.eigenvalues[0] = f64::NAN;
        assert!(bad.validate().is_err());
    }
}
