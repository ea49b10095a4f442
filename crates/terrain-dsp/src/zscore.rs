//! z-score normaliser (ALGORITHMS.md §1.7): column mean and standard deviation
//! with ddof = 1; a constant column gets sd := 1 so that it maps to 0 rather than
//! NaN. Fitted on training data for classification, on the path being clustered
//! for clustering.

use serde::{Deserialize, Serialize};

use crate::error::{DspError, check_len, invalid};
use terrain_math::CheckError;
use terrain_math::check::check_finite;

/// A fitted z-score normaliser. Serialisable; [`ZScore::validate`] checks a
/// deserialised one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZScore {
    /// Column means.
    pub mean: Vec<f64>,
    /// Column standard deviations (ddof = 1), all finite and positive.
    pub sd: Vec<f64>,
}

impl ZScore {
    /// Fits on `data`, a row-major matrix with `n_cols` columns and at least 2 rows
    /// of finite values.
    pub fn fit(data: &[f64], n_cols: usize) -> Result<Self, DspError> {
        let n = check_matrix("z-score", data, n_cols, 2)?;
        let mut mean = vec![0.0; n_cols];
        for row in data.chunks_exact(n_cols) {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v;
            }
        }
        for m in &mut mean {
            *m /= n as f64;
        }
        // Two passes: the textbook Σx² − n·x̄² cancels badly on gravity-offset data.
        let mut var = vec![0.0; n_cols];
        for row in data.chunks_exact(n_cols) {
            for ((s, v), m) in var.iter_mut().zip(row).zip(&mean) {
                let d = v - m;
                *s += d * d;
            }
        }
        let sd = var
            .iter()
            .map(|s| {
                let sd = (s / (n as f64 - 1.0)).sqrt();
                if sd > 0.0 { sd } else { 1.0 }
            })
            .collect();
        Ok(ZScore { mean, sd })
    }

    /// Number of columns.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Checks a deserialised normaliser: equal lengths, finite means, finite
    /// positive sds.
    pub fn validate(&self) -> Result<(), DspError> {
        check_len("z-score sd", self.sd.len(), self.mean.len())?;
        check_finite("z-score mean", &self.mean, 1)?;
        if let Some(v) = self.sd.iter().find(|v| !(v.is_finite() && **v > 0.0)) {
            return Err(invalid("z-score sd", v, "must be finite and positive"));
        }
        Ok(())
    }

    /// Normalises one row in place. No allocation.
    pub fn transform_row(&self, row: &mut [f64]) -> Result<(), DspError> {
        check_len("row", row.len(), self.dim())?;
        for ((v, m), s) in row.iter_mut().zip(&self.mean).zip(&self.sd) {
            *v = (*v - m) / s;
        }
        Ok(())
    }

    /// Normalises every row of a row-major matrix in place.
    pub fn transform(&self, data: &mut [f64]) -> Result<(), DspError> {
        if self.dim() == 0 || !data.len().is_multiple_of(self.dim()) {
            return Err(CheckError::Length {
                what: "matrix",
                got: data.len(),
                expected: self.dim() * (data.len() / self.dim().max(1)),
            }
            .into());
        }
        for row in data.chunks_exact_mut(self.dim()) {
            self.transform_row(row)?;
        }
        Ok(())
    }
}

/// Checks a row-major matrix for a fit; returns its row count.
pub(crate) fn check_matrix(
    what: &'static str,
    data: &[f64],
    n_cols: usize,
    min_rows: usize,
) -> Result<usize, DspError> {
    if n_cols == 0 {
        return Err(invalid("n_cols", 0, "at least one column is needed"));
    }
    if !data.len().is_multiple_of(n_cols) {
        return Err(CheckError::Length {
            what: "matrix (not a whole number of rows)",
            got: data.len(),
            expected: data.len() / n_cols * n_cols,
        }
        .into());
    }
    let n = data.len() / n_cols;
    if n < min_rows {
        return Err(CheckError::TooFewRows {
            what,
            got: n,
            needed: min_rows,
        }
        .into());
    }
    check_finite(what, data, n_cols)?;
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oracle;

    #[test]
    fn matches_oracle_and_standardises() {
        let rows: Vec<Vec<f64>> = (0..50)
            .map(|i| {
                let x = i as f64;
                vec![9.81 + (x * 0.7).sin(), x * x, 3.0]
            })
            .collect();
        let flat: Vec<f64> = rows.concat();
        let z = ZScore::fit(&flat, 3).unwrap();
        let (mean, sd) = oracle::zscore_stats(&rows);
        for j in 0..3 {
            assert!((z.mean[j] - mean[j]).abs() <= 1e-12 * mean[j].abs().max(1.0));
            assert!((z.sd[j] - sd[j]).abs() <= 1e-12 * sd[j]);
        }
        assert_eq!(z.sd[2], 1.0, "constant column gets sd 1");
        let mut t = flat.clone();
        z.transform(&mut t).unwrap();
        let again = ZScore::fit(&t, 3).unwrap();
        assert!(again.mean.iter().all(|m| m.abs() < 1e-12));
        assert!((again.sd[0] - 1.0).abs() < 1e-12 && (again.sd[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_input() {
        assert!(matches!(
            ZScore::fit(&[1.0, 2.0], 2),
            Err(DspError::Check(CheckError::TooFewRows { got: 1, .. }))
        ));
        assert!(matches!(
            ZScore::fit(&[1.0, 2.0, 3.0], 2),
            Err(DspError::Check(CheckError::Length { .. }))
        ));
        assert!(matches!(
            ZScore::fit(&[1.0, f64::NAN, 3.0, 4.0], 2),
            Err(DspError::Check(CheckError::NonFinite { index: 1, .. }))
        ));
        assert!(ZScore::fit(&[], 0).is_err());
        let z = ZScore::fit(&[1.0, 2.0, 3.0, 5.0], 2).unwrap();
        assert!(z.transform_row(&mut [0.0; 3]).is_err());
        assert!(z.transform(&mut [0.0; 3]).is_err());
    }

    #[test]
    fn validate_catches_corrupt_state() {
        let good = ZScore {
            mean: vec![0.0, 1.0],
            sd: vec![1.0, 2.0],
        };
        assert!(good.validate().is_ok());
        let mut bad = good.clone();
        bad.sd[1] = 0.0;
        assert!(bad.validate().is_err());
        let mut bad = good.clone();
        bad.mean[0] = f64::INFINITY;
        assert!(bad.validate().is_err());
        let mut bad = good;
        bad.sd.pop();
        assert!(bad.validate().is_err());
    }
}
