//! One feature configuration of the classifiers report, as `--configs`
//! names it (`[log]KIND/CHANNELS[/nodc][/wheel]`, or `wheel`).

use std::fmt;
use std::str::FromStr;

use terrain_dsp::{Channel, Compression, DcBin, FeatureConfig, FeatureKind, WheelFeatureParams};

/// One feature configuration of the report, as `--configs` names it.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigSpec {
    /// Descriptor.
    pub kind: FeatureKind,
    /// Log compression with the default floor, or none.
    pub log: bool,
    /// The six axes, or `az` alone.
    pub six: bool,
    /// The DC bin dropped.
    pub no_dc: bool,
    /// The wheel features appended.
    pub wheel: bool,
    /// The wheel features only (no IMU column; `wheel` is set too).
    pub wheel_only: bool,
}

impl FromStr for ConfigSpec {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let bad = |why: &str| {
            format!(
                "configuration `{s}`: {why}; expected [log]KIND/CHANNELS[/nodc], e.g. loglb/six/nodc"
            )
        };
        if s == "wheel" {
            return Ok(ConfigSpec {
                kind: FeatureKind::Lb,
                log: false,
                six: false,
                no_dc: false,
                wheel: true,
                wheel_only: true,
            });
        }
        let mut parts = s.split('/').peekable();
        let kind_s = parts.next().unwrap_or_default();
        let (log, kind_s) = match kind_s.strip_prefix("log") {
            Some(rest) => (true, rest),
            None => (false, kind_s),
        };
        let kind: FeatureKind = kind_s.parse().map_err(|e| bad(&format!("{e}")))?;
        let six = match parts.next() {
            Some("az") => false,
            Some("six") => true,
            Some(other) => return Err(bad(&format!("channels `{other}` (az or six)"))),
            None => return Err(bad("no channels")),
        };
        let no_dc = parts.next_if_eq(&"nodc").is_some();
        let wheel = parts.next_if_eq(&"wheel").is_some();
        if let Some(other) = parts.next() {
            return Err(bad(&format!(
                "`{other}` (only nodc, then wheel, may follow the channels)"
            )));
        }
        let spec = ConfigSpec {
            kind,
            log,
            six,
            no_dc,
            wheel,
            wheel_only: false,
        };
        spec.config().validate().map_err(|e| bad(&e.to_string()))?;
        Ok(spec)
    }
}

impl fmt::Display for ConfigSpec {
    /// The table heading: `LB six`, `logLB six noDC`, `logLB six + wheel`,
    /// `wheel`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.wheel_only {
            return f.write_str("wheel");
        }
        let kind = match self.kind {
            FeatureKind::Das => "DAS".to_string(),
            FeatureKind::Lb => "LB".to_string(),
            FeatureKind::Ld => "LD".to_string(),
            FeatureKind::Le(m) => format!("LE{m}"),
        };
        write!(
            f,
            "{}{kind} {}{}",
            if self.log { "log" } else { "" },
            if self.six { "six" } else { "az" },
            if self.no_dc { " noDC" } else { "" }
        )?;
        if self.wheel {
            f.write_str(" + wheel")?;
        }
        Ok(())
    }
}

impl ConfigSpec {
    /// The feature configuration.
    pub fn config(&self) -> FeatureConfig {
        FeatureConfig {
            channels: if self.six {
                Channel::SIX_AXES.to_vec()
            } else {
                vec![Channel::Az]
            },
            features: self.kind,
            compression: if self.log {
                Compression::LOG
            } else {
                Compression::None
            },
            dc: if self.no_dc { DcBin::Drop } else { DcBin::Keep },
            // Wheel alone keeps no IMU column (the stack is still framed,
            // so the windows are those of every other configuration).
            columns: self.wheel_only.then(Vec::new),
            wheel: self.wheel.then(WheelFeatureParams::default),
            ..FeatureConfig::default()
        }
    }

    /// The same configuration without the wheel features, for the
    /// comparisons (`None` for wheel alone).
    pub(super) fn imu_part(&self) -> Option<ConfigSpec> {
        (!self.wheel_only).then(|| ConfigSpec {
            wheel: false,
            ..self.clone()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classifiers::DEFAULT_CONFIGS;

    #[test]
    fn specs_parse_and_name_their_configuration() {
        let s: ConfigSpec = "loglb/six/nodc".parse().unwrap();
        assert_eq!(s.to_string(), "logLB six noDC");
        let c = s.config();
        assert_eq!(
            (c.channels.len(), c.compression, c.dc),
            (6, Compression::LOG, DcBin::Drop)
        );
        assert_eq!(c.column_names()[0], "ax.loglb1");
        assert_eq!(
            "das/az".parse::<ConfigSpec>().unwrap().to_string(),
            "DAS az"
        );
        assert_eq!(
            "logle:16/az".parse::<ConfigSpec>().unwrap().to_string(),
            "logLE16 az"
        );
        for bad in [
            "lb",
            "lb/all",
            "lb/az/dc",
            "mfcc/az",
            "ld/az/nodc",
            "lb/az/nodc/x",
            "lb/az/wheel/nodc",
            "wheel/az",
        ] {
            let e = bad.parse::<ConfigSpec>().unwrap_err();
            assert!(e.contains(bad), "{e}");
        }
        let w: ConfigSpec = "loglb/six/wheel".parse().unwrap();
        assert_eq!(w.to_string(), "logLB six + wheel");
        let c = w.config();
        assert_eq!(
            (c.dim(), c.column_names()[36].as_str()),
            (44, "wheel.cur_l")
        );
        assert_eq!(w.imu_part().unwrap(), "loglb/six".parse().unwrap());
        let alone: ConfigSpec = "wheel".parse().unwrap();
        assert_eq!(
            (alone.to_string().as_str(), alone.config().dim()),
            ("wheel", 8)
        );
        assert!(alone.imu_part().is_none());
        assert_eq!(
            "lb/az/nodc/wheel"
                .parse::<ConfigSpec>()
                .unwrap()
                .to_string(),
            "LB az noDC + wheel"
        );
        for spec in DEFAULT_CONFIGS.split(',') {
            assert!(spec.parse::<ConfigSpec>().is_ok(), "{spec}");
        }
    }
}
