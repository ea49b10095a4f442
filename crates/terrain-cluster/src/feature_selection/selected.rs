//! [`SelectedFeatures`]: a selection result as a feature configuration.
//!
//! A selection picks columns of the feature stack a [`FeatureConfig`]
//! describes (for the thesis: the 64 DAS bins of `az`, columns
//! `az.das0 … az.das63`). The result keeps that base configuration, the chosen
//! column indices into its stack, their names, and, for spectral columns,
//! their centre frequencies, so that the daemon can compute exactly the base
//! columns and keep the chosen ones, and a reader can see which bands were
//! chosen.
//!
//! **Frequencies.** DAS (and LE) column n of a channel is bin n of a window of
//! M samples at fs Hz, i.e. n·fs/M Hz (fs = 100, M = 128: 0.78 Hz per bin).
//! An LB column is the mean of a band of bins; its frequency is the mean of
//! its bins' frequencies. LD columns have no frequency, and `bands_hz` is
//! then empty.

use serde::{Deserialize, Serialize};
use terrain_dsp::{FeatureConfig, FeatureKind, LogBinning};

use super::error::{SelectionError, check_columns, check_len, check_matrix};

/// The selected columns of a base feature stack. Plain data for a TOML/JSON
/// file: `Default` is the six LB columns of `az`, and [`validate`](Self::validate)
/// checks a deserialised value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SelectedFeatures {
    /// The configuration whose columns are selected from.
    pub base: FeatureConfig,
    /// Indices into `base.column_names()`, in output order.
    pub columns: Vec<usize>,
    /// `base.column_names()[c]` for each selected column c.
    pub names: Vec<String>,
    /// Centre frequency in Hz of each selected column (one per column), or
    /// empty for a base without frequencies (LD).
    #[serde(default)]
    pub bands_hz: Vec<f64>,
}

impl Default for SelectedFeatures {
    fn default() -> Self {
        let base = FeatureConfig::default();
        let columns: Vec<usize> = (0..base.dim()).collect();
        // The default configuration is valid, so this cannot fail; fall back to
        // an empty band list rather than panic.
        Self::from_columns(base.clone(), columns.clone()).unwrap_or(Self {
            names: base.column_names(),
            base,
            columns,
            bands_hz: Vec::new(),
        })
    }
}

impl SelectedFeatures {
    /// The columns `columns` of `base`, with their names and frequencies.
    ///
    /// Errors: an invalid base, a column out of range or listed twice.
    pub fn from_columns(base: FeatureConfig, columns: Vec<usize>) -> Result<Self, SelectionError> {
        base.validate()?;
        check_columns("feature configuration", &columns, base.dim())?;
        let all = base.column_names();
        let names = columns.iter().map(|&c| all[c].clone()).collect();
        let bands_hz = match column_frequencies_hz(&base) {
            Some(f) if f.len() == all.len() => columns.iter().map(|&c| f[c]).collect(),
            _ => Vec::new(),
        };
        Ok(Self {
            base,
            columns,
            names,
            bands_hz,
        })
    }

    /// Number of selected columns.
    pub fn dim(&self) -> usize {
        self.columns.len()
    }

    /// Checks a deserialised value: a valid base, columns in range and
    /// distinct, names and frequencies matching the base.
    pub fn validate(&self) -> Result<(), SelectionError> {
        let fresh = Self::from_columns(self.base.clone(), self.columns.clone())?;
        check_len("selected names", self.names.len(), self.columns.len())?;
        if let Some((got, want)) = self.names.iter().zip(&fresh.names).find(|(a, b)| a != b) {
            return Err(super::error::invalid(
                "names",
                format!("{got} (expected {want})"),
                "must be the base configuration's names of the selected columns",
            ));
        }
        check_len(
            "selected bands_hz",
            self.bands_hz.len(),
            fresh.bands_hz.len(),
        )?;
        if let Some((got, want)) = self
            .bands_hz
            .iter()
            .zip(&fresh.bands_hz)
            .find(|(a, b)| (*a - *b).abs() > 1e-9 * b.abs().max(1.0))
        {
            return Err(super::error::invalid(
                "bands_hz",
                format!("{got} (expected {want})"),
                "must be the centre frequencies of the selected columns",
            ));
        }
        Ok(())
    }

    /// The selected columns of a row-major matrix of the base's full stack
    /// (`n × base.dim()`), as a row-major `n × dim()` matrix.
    pub fn select(&self, x: &[f64]) -> Result<Vec<f64>, SelectionError> {
        let d = self.base.dim();
        check_matrix("base feature matrix", x, d)?;
        check_columns("feature configuration", &self.columns, d)?;
        Ok(super::error::gather_columns(x, d, &self.columns))
    }
}

/// Centre frequency in Hz of every column of `base`'s stack, or `None` for LD.
/// DAS/LE bin n ↔ n·fs/M; an LB column is the mean over its bins.
pub fn column_frequencies_hz(base: &FeatureConfig) -> Option<Vec<f64>> {
    let bin_hz = base.sample_rate_hz / base.window as f64;
    let per_channel: Vec<f64> = match base.features {
        FeatureKind::Das => (0..base.window / 2).map(|n| n as f64 * bin_hz).collect(),
        FeatureKind::Le(m) => (0..m).map(|n| n as f64 * bin_hz).collect(),
        FeatureKind::Lb => {
            let lb = LogBinning::new(base.window / 2).ok()?;
            (0..lb.bins())
                .map(|i| {
                    let r = lb.bin_range(i);
                    let len = r.len() as f64;
                    r.map(|n| n as f64 * bin_hz).sum::<f64>() / len
                })
                .collect()
        }
        FeatureKind::Ld => return None,
    };
    Some(per_channel.repeat(base.channels.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_dsp::Channel;
    use terrain_math::CheckError;

    fn das(channels: Vec<Channel>) -> FeatureConfig {
        FeatureConfig {
            channels,
            features: FeatureKind::Das,
            ..FeatureConfig::default()
        }
    }

    #[test]
    fn das_bins_in_hz() {
        let s = SelectedFeatures::from_columns(das(vec![Channel::Az]), vec![3, 0, 63]).unwrap();
        assert_eq!(s.names, vec!["az.das3", "az.das0", "az.das63"]);
        // bin n ↔ n·100/128 Hz.
        assert_eq!(
            s.bands_hz,
            vec![3.0 * 100.0 / 128.0, 0.0, 63.0 * 100.0 / 128.0]
        );
        s.validate().unwrap();
        let two = SelectedFeatures::from_columns(das(vec![Channel::Az, Channel::Ax]), vec![64 + 5])
            .unwrap();
        assert_eq!(two.names, vec!["ax.das5"]);
        assert_eq!(two.bands_hz, vec![5.0 * 100.0 / 128.0]);
    }

    #[test]
    fn default_is_lb_and_valid() {
        let s = SelectedFeatures::default();
        s.validate().unwrap();
        assert_eq!(s.dim(), 6);
        assert_eq!(s.bands_hz[0], 0.0);
        assert!((s.bands_hz[2] - 2.5 * 100.0 / 128.0).abs() < 1e-12);
        let ld = SelectedFeatures::from_columns(
            FeatureConfig {
                features: FeatureKind::Ld,
                ..FeatureConfig::default()
            },
            vec![1],
        )
        .unwrap();
        assert!(ld.bands_hz.is_empty());
    }

    #[test]
    fn validation_rules() {
        assert!(matches!(
            SelectedFeatures::from_columns(das(vec![Channel::Az]), vec![64]),
            Err(SelectionError::ColumnOutOfRange {
                column: 64,
                columns: 64,
                ..
            })
        ));
        assert!(SelectedFeatures::from_columns(das(vec![Channel::Az]), vec![1, 1]).is_err());
        let mut s = SelectedFeatures::from_columns(das(vec![Channel::Az]), vec![1, 2]).unwrap();
        s.names[0] = "az.das9".into();
        assert!(matches!(
            s.validate(),
            Err(SelectionError::Check(CheckError::InvalidParam {
                field: "names",
                ..
            }))
        ));
        let mut s = SelectedFeatures::from_columns(das(vec![Channel::Az]), vec![1, 2]).unwrap();
        s.bands_hz[1] = 7.0;
        assert!(matches!(
            s.validate(),
            Err(SelectionError::Check(CheckError::InvalidParam {
                field: "bands_hz",
                ..
            }))
        ));
        s.bands_hz.pop();
        assert!(s.validate().is_err());
    }

    #[test]
    fn serde_round_trip_and_select() {
        let s = SelectedFeatures::from_columns(das(vec![Channel::Az]), vec![10, 2]).unwrap();
        let text = serde_json::to_string(&s).unwrap();
        let back: SelectedFeatures = serde_json::from_str(&text).unwrap();
        assert_eq!(back, s);
        back.validate().unwrap();
        assert!(
            serde_json::from_str::<SelectedFeatures>(&text.replace("\"names\"", "\"nombres\""))
                .is_err()
        );
        let x: Vec<f64> = (0..128).map(f64::from).collect();
        assert_eq!(s.select(&x).unwrap(), vec![10.0, 2.0, 74.0, 66.0]);
        assert!(s.select(&x[..100]).is_err());
    }
}
