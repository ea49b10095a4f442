//! z-score normaliser (ALGORITHMS.md §1.7): column mean and standard deviation
//! with ddof = 1; a constant column gets sd := 1 so that it maps to 0 rather than
//! NaN. Fitted on training data for classification, on the path being clustered
//! for clustering.
//!
//! **sd floor** ([`ZScoreParams::min_relative_sd`], issue 12): a feature whose
//! training sd is tiny relative to its magnitude (the gravity bin of `az`: mean
//! 1256, sd 0.68 on one drive) gets huge z-values for an offset that another
//! drive (another tilt, another sensor temperature) brings, and then dominates
//! every distance (kNN, PNN, the SVM's RBF, the MLP). The floor
//! `sd := max(sd, r·|mean|)` bounds the z-value of a relative offset δ by δ/r.
//! [`ZScore::fit`] keeps the dissertation's normaliser (no floor, r = 0; the
//! clustering of one path uses it); classification fits with
//! [`ZScoreParams::CLASSIFICATION`] (r = 0.01), the value chosen by
//! held-out-run evaluation in `docs/results/transfer.md`. The fitted `sd` holds
//! the floored value, so a model file's normaliser needs no code to apply it,
//! and an old model file (without the `min_relative_sd` field, read as 0)
//! normalises exactly as before.

use serde::{Deserialize, Serialize};

use crate::error::{DspError, check_len, invalid};
use terrain_math::CheckError;
use terrain_math::check::check_finite;

/// Options of a z-score fit; see the module documentation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZScoreParams {
    /// Floor of each column's sd relative to the magnitude of its mean:
    /// `sd := max(sd, min_relative_sd·|mean|)`. Finite and in [0, 1]. Default
    /// 0 (the dissertation's normaliser); classification uses
    /// [`ZScoreParams::CLASSIFICATION`].
    pub min_relative_sd: f64,
}

impl Default for ZScoreParams {
    fn default() -> Self {
        ZScoreParams {
            min_relative_sd: 0.0,
        }
    }
}

impl ZScoreParams {
    /// The normaliser of the classifiers (training, model files): an sd floor
    /// of 1 % of |mean|, chosen by held-out-run evaluation on BorealTC
    /// (`docs/results/transfer.md`): it leaves every LB and DAS bin whose
    /// spread is more than 1 % of its level unchanged and caps the weight of
    /// the gravity bin.
    pub const CLASSIFICATION: ZScoreParams = ZScoreParams {
        min_relative_sd: 0.01,
    };

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), DspError> {
        let r = self.min_relative_sd;
        if !(r.is_finite() && (0.0..=1.0).contains(&r)) {
            return Err(invalid(
                "min_relative_sd",
                r,
                "must be finite and in [0, 1]",
            ));
        }
        Ok(())
    }
}

/// A fitted z-score normaliser. Serialisable; [`ZScore::validate`] checks a
/// deserialised one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZScore {
    /// Column means.
    pub mean: Vec<f64>,
    /// Column standard deviations (ddof = 1) after the floor, all finite and
    /// positive.
    pub sd: Vec<f64>,
    /// The floor the fit applied ([`ZScoreParams::min_relative_sd`]); absent
    /// in model files written before it existed, which had none (0).
    #[serde(default)]
    pub min_relative_sd: f64,
}

impl ZScore {
    /// Fits on `data`, a row-major matrix with `n_cols` columns and at least 2 rows
    /// of finite values, without an sd floor (the dissertation's normaliser).
    pub fn fit(data: &[f64], n_cols: usize) -> Result<Self, DspError> {
        Self::fit_with(data, n_cols, &ZScoreParams::default())
    }

    /// Fits with the options `params` (the sd floor).
    pub fn fit_with(data: &[f64], n_cols: usize, params: &ZScoreParams) -> Result<Self, DspError> {
        params.validate()?;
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
        let r = params.min_relative_sd;
        let sd = var
            .iter()
            .zip(&mean)
            .map(|(s, m)| {
                let sd = (s / (n as f64 - 1.0)).sqrt().max(r * m.abs());
                if sd > 0.0 { sd } else { 1.0 }
            })
            .collect();
        Ok(ZScore {
            mean,
            sd,
            min_relative_sd: r,
        })
    }

    /// Number of columns.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Checks a deserialised normaliser: equal lengths, finite means, finite
    /// positive sds, a valid floor.
    pub fn validate(&self) -> Result<(), DspError> {
        ZScoreParams {
            min_relative_sd: self.min_relative_sd,
        }
        .validate()?;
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
            min_relative_sd: 0.0,
        };
        assert!(good.validate().is_ok());
        let mut bad = good.clone();
        bad.sd[1] = 0.0;
        assert!(bad.validate().is_err());
        let mut bad = good.clone();
        bad.mean[0] = f64::INFINITY;
        assert!(bad.validate().is_err());
        let mut bad = good.clone();
        bad.min_relative_sd = -0.1;
        assert!(bad.validate().is_err());
        let mut bad = good;
        bad.sd.pop();
        assert!(bad.validate().is_err());
    }

    #[test]
    fn sd_floor_caps_the_z_value_of_a_relative_offset() {
        // A gravity-like column (mean 1256, sd ≈ 0.7) and an ordinary one.
        let flat: Vec<f64> = (0..100)
            .flat_map(|i| {
                let x = i as f64;
                [1256.0 + 0.7 * (x * 0.9).sin(), 10.0 + 5.0 * (x * 0.3).cos()]
            })
            .collect();
        let plain = ZScore::fit(&flat, 2).unwrap();
        let floored = ZScore::fit_with(&flat, 2, &ZScoreParams::CLASSIFICATION).unwrap();
        assert_eq!(plain.min_relative_sd, 0.0);
        assert_eq!(floored.min_relative_sd, 0.01);
        assert!(plain.sd[0] < 1.0, "{}", plain.sd[0]);
        assert!((floored.sd[0] - 12.56 * plain.mean[0] / 1256.0).abs() < 0.01);
        // The ordinary column's spread is far above 1 % of its level: unchanged.
        assert_eq!(floored.sd[1], plain.sd[1]);
        // An offset of 0.4 % of the level: z ≈ 7 without the floor, ≤ 0.4 with it.
        let mut row = [1256.0 * 1.004, 10.0];
        let mut row2 = row;
        plain.transform_row(&mut row).unwrap();
        floored.transform_row(&mut row2).unwrap();
        assert!(row[0] > 5.0, "{}", row[0]);
        assert!(row2[0] < 0.41, "{}", row2[0]);
        for r in [-0.01, 1.5, f64::NAN] {
            assert!(ZScore::fit_with(&flat, 2, &ZScoreParams { min_relative_sd: r }).is_err());
        }
    }

    #[test]
    fn a_normaliser_without_the_floor_field_reads_as_before() {
        let z: ZScore = serde_json::from_str(r#"{"mean":[1.0,2.0],"sd":[0.5,3.0]}"#).unwrap();
        assert_eq!(z.min_relative_sd, 0.0);
        z.validate().unwrap();
        let mut row = [2.0, 5.0];
        z.transform_row(&mut row).unwrap();
        assert_eq!(row, [2.0, 1.0]);
    }
}
