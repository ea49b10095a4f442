//! Feature configuration files (`features.toml`): one [`FeatureConfig`] as
//! TOML, written by `terrain-cluster select` and read by `--feature-config`
//! in `terraind` (features, train, eval) and `terrain-cluster`.
//!
//! The file is the configuration's serde form, so a file that parses and
//! validates gives exactly the columns the writer computed:
//!
//! ```toml
//! window = 128
//! hop = 100
//! sample_rate_hz = 100.0
//! gap_tolerance = 1.5
//! channels = ["az"]
//! features = "das"
//! columns = [2, 5, 9, 17, 30, 41]
//! ```
//!
//! Two keys are optional because files written before they existed lack
//! them: `compression` (`"none"`, the default, or `"log:FLOOR"`) and `dc`
//! (`"keep"`, the default, or `"drop"`); see `Compression` and `DcBin`.
//!
//! A third optional table, `[wheel]` (with `max_age_ms = 1000.0`, itself
//! optional), appends the wheel features (`wheel_features`); without it
//! there are none.
//!
//! Unknown keys are refused (a misspelt `column` must not silently mean
//! "every column").

use std::path::Path;

use crate::error::DspError;
use crate::features::FeatureConfig;

impl FeatureConfig {
    /// Parses and validates a feature file's text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, DspError> {
        let config: FeatureConfig = toml::from_str(text).map_err(|e| DspError::FeatureFile {
            path: origin.to_string(),
            reason: e.to_string(),
        })?;
        config.validate().map_err(|e| DspError::FeatureFile {
            path: origin.to_string(),
            reason: e.to_string(),
        })?;
        Ok(config)
    }

    /// Reads and validates a feature file.
    pub fn read_toml(path: &Path) -> Result<Self, DspError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| DspError::FeatureFile {
            path: origin.clone(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text, &origin)
    }

    /// The configuration as feature-file text, after `header` (each line
    /// written as a `#` comment: what made the file, the bands chosen).
    pub fn to_toml_string(&self, header: &str) -> Result<String, DspError> {
        self.validate()?;
        let body = toml::to_string(self).map_err(|e| DspError::FeatureFile {
            path: "(serialising)".to_string(),
            reason: e.to_string(),
        })?;
        let mut text = String::with_capacity(header.len() + body.len() + 64);
        for line in header.lines() {
            text.push_str("# ");
            text.push_str(line);
            text.push('\n');
        }
        text.push_str(&body);
        Ok(text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Channel, FeatureKind};

    #[test]
    fn wheel_table_round_trips_and_defaults() {
        let c = FeatureConfig {
            wheel: Some(crate::WheelFeatureParams { max_age_ms: 250.0 }),
            ..FeatureConfig::default()
        };
        let text = c.to_toml_string("wheel").unwrap();
        assert!(
            text.contains("[wheel]") && text.contains("max_age_ms = 250.0"),
            "{text}"
        );
        assert_eq!(FeatureConfig::from_toml_str(&text, "t").unwrap(), c);
        let bare = "channels = [\"az\"]\nwindow = 128\nhop = 100\nsample_rate_hz = 100.0\ngap_tolerance = 1.5\nfeatures = \"lb\"\n[wheel]\n";
        let back = FeatureConfig::from_toml_str(bare, "t").unwrap();
        assert_eq!(back.wheel, Some(crate::WheelFeatureParams::default()));
        let e = FeatureConfig::from_toml_str(&bare.replace("[wheel]", "[wheel]\nmax_age = 3"), "t");
        assert!(e.is_err(), "unknown wheel key");
    }

    #[test]
    fn round_trip_with_columns() {
        let c = FeatureConfig {
            channels: vec![Channel::Az, Channel::Gx],
            features: FeatureKind::Das,
            columns: Some(vec![70, 3, 9]),
            ..FeatureConfig::default()
        };
        let text = c.to_toml_string("made by a test\nbands 1 2 3").unwrap();
        assert!(
            text.starts_with("# made by a test\n# bands 1 2 3\n"),
            "{text}"
        );
        let back = FeatureConfig::from_toml_str(&text, "t.toml").unwrap();
        assert_eq!(back, c);
        assert_eq!(back.column_names(), ["gx.das6", "az.das3", "az.das9"]);
    }

    #[test]
    fn compression_and_dc_round_trip_and_old_files_read_as_raw() {
        let c = FeatureConfig {
            channels: vec![Channel::Az, Channel::Gx],
            features: FeatureKind::Lb,
            compression: crate::Compression::Log { floor: 0.01 },
            dc: crate::DcBin::Drop,
            ..FeatureConfig::default()
        };
        let text = c.to_toml_string("log LB").unwrap();
        assert!(
            text.contains("compression = \"log:0.01\"") && text.contains("dc = \"drop\""),
            "{text}"
        );
        let back = FeatureConfig::from_toml_str(&text, "t.toml").unwrap();
        assert_eq!(back, c);
        assert_eq!(back.column_names()[0], "az.loglb1");
        // A file written before the two keys existed: raw values, DC kept,
        // written back unchanged.
        let old = "window = 128\nhop = 100\nsample_rate_hz = 100.0\ngap_tolerance = 1.5\nchannels = [\"az\"]\nfeatures = \"das\"\ncolumns = [2, 5]\n";
        let back = FeatureConfig::from_toml_str(old, "old.toml").unwrap();
        assert_eq!(back.compression, crate::Compression::None);
        assert_eq!(back.dc, crate::DcBin::Keep);
        assert_eq!(back.to_toml_string("").unwrap(), old);
        let e =
            FeatureConfig::from_toml_str(&format!("{old}compression = \"log:-1\"\n"), "bad.toml")
                .unwrap_err()
                .to_string();
        assert!(e.contains("bad.toml") && e.contains("log:-1"), "{e}");
    }

    #[test]
    fn every_key_but_columns_is_required() {
        // A feature file fixes the model's columns: a missing window must not
        // silently become the default one.
        let e = FeatureConfig::from_toml_str("features = \"ld\"\n", "t.toml").unwrap_err();
        assert!(e.to_string().contains("missing field `window`"), "{e}");
        let full = FeatureConfig::default().to_toml_string("").unwrap();
        assert_eq!(
            FeatureConfig::from_toml_str(&full, "t.toml").unwrap(),
            FeatureConfig::default()
        );
    }

    #[test]
    fn errors_name_the_file_and_value() {
        let base = FeatureConfig::default().to_toml_string("").unwrap();
        let with = |extra: &str| format!("{base}{extra}\n");
        let e = FeatureConfig::from_toml_str(&with("column = [1]"), "sel.toml").unwrap_err();
        assert!(e.to_string().contains("sel.toml"), "{e}");
        assert!(e.to_string().contains("unknown field `column`"), "{e}");
        let e = FeatureConfig::from_toml_str(&with("columns = [6]"), "sel.toml").unwrap_err();
        let s = e.to_string();
        assert!(
            s.contains("sel.toml") && s.contains("columns") && s.contains('6'),
            "{s}"
        );
        let e = FeatureConfig::from_toml_str(&with("columns = [1, 1]"), "sel.toml").unwrap_err();
        assert!(e.to_string().contains("twice"), "{e}");
        let e = FeatureConfig::from_toml_str(&with("columns = []"), "sel.toml").unwrap_err();
        assert!(e.to_string().contains("at least one"), "{e}");
        let e = FeatureConfig::read_toml(Path::new("/nonexistent/f.toml")).unwrap_err();
        assert!(e.to_string().contains("/nonexistent/f.toml"), "{e}");
    }
}
