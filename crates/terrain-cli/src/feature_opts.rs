//! The feature flags every command that computes features takes, and their
//! validated [`FeatureConfig`].

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use terrain_dsp::{
    Channel, Compression, DcBin, DspError, FeatureConfig, FeatureKind, WheelFeatureParams,
};

/// `--wheel`: whether the wheel features are appended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WheelArg {
    /// IMU features only (the default).
    Off,
    /// Append the eight wheel features (`wheel.cur_l` …); the input must
    /// carry wheel-service data.
    On,
}

/// A `--channels` item: a channel, or `all` (the six raw axes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ChannelArg {
    /// Longitudinal acceleration.
    Ax,
    /// Lateral acceleration.
    Ay,
    /// Vertical acceleration.
    Az,
    /// Roll rate (BorealTC's wx).
    #[value(alias = "wx")]
    Gx,
    /// Pitch rate (BorealTC's wy).
    #[value(alias = "wy")]
    Gy,
    /// Yaw rate (BorealTC's wz).
    #[value(alias = "wz")]
    Gz,
    /// Acceleration magnitude.
    Amag,
    /// The six raw axes ax, ay, az, gx, gy, gz.
    All,
}

/// The channels a `--channels` list names: `all` alone is the six axes, every
/// other item is one channel, in the order given.
pub fn channels_of(list: &[ChannelArg]) -> Result<Vec<Channel>> {
    if list == [ChannelArg::All] {
        return Ok(Channel::SIX_AXES.to_vec());
    }
    list.iter()
        .map(|c| {
            Ok(match c {
                ChannelArg::Ax => Channel::Ax,
                ChannelArg::Ay => Channel::Ay,
                ChannelArg::Az => Channel::Az,
                ChannelArg::Gx => Channel::Gx,
                ChannelArg::Gy => Channel::Gy,
                ChannelArg::Gz => Channel::Gz,
                ChannelArg::Amag => Channel::Amag,
                ChannelArg::All => bail!(
                    "--channels: `all` stands for the six axes on its own; list {} channels instead",
                    list.len()
                ),
            })
        })
        .collect()
}

/// `--features`: the per-channel descriptor. Not a closed set (`le:M` takes
/// a count), so it is parsed by the library's `FromStr`.
fn parse_features(s: &str) -> Result<FeatureKind, DspError> {
    s.parse()
}

/// `--compression`: none, log or log:FLOOR (the library's `FromStr`, which
/// validates the floor).
fn parse_compression(s: &str) -> Result<Compression, DspError> {
    s.parse()
}

/// `--dc`: keep or drop.
fn parse_dc(s: &str) -> Result<DcBin, DspError> {
    s.parse()
}

/// What a command computes when its feature flags are not given: each
/// command that computes features names its defaults here.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureDefaults {
    /// Channels without `--channels`.
    pub channels: Vec<Channel>,
    /// Descriptor without `--features`.
    pub features: FeatureKind,
    /// Compression without `--compression`.
    pub compression: Compression,
    /// DC bin without `--dc`; a descriptor without a DC bin (LD) keeps
    /// "nothing to drop" rather than failing on a default it did not ask for.
    pub dc: DcBin,
}

impl FeatureDefaults {
    /// `az`, raw values, DC kept, with `features` (the defaults of every
    /// command but `terraind train`).
    pub fn raw(features: FeatureKind) -> Self {
        FeatureDefaults {
            channels: vec![Channel::Az],
            features,
            compression: Compression::None,
            dc: DcBin::Keep,
        }
    }
}

/// The feature options shared by every command that computes features: the
/// flags, or a feature file written by `terrain-cluster select`.
#[derive(Debug, Clone, Args)]
pub struct FeatureOpts {
    /// Feature configuration file (TOML, as `terrain-cluster select --out`
    /// writes it); replaces the other feature flags.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["channels", "features", "window", "hop", "sample_rate", "compression", "dc", "wheel", "wheel_max_age_ms"])]
    pub feature_config: Option<PathBuf>,
    /// Channels, comma-separated: ax, ay, az, gx, gy, gz (or wx, wy, wz), amag,
    /// or `all` (the six axes) [default: az; `terraind train`: all].
    #[arg(long, value_enum, value_delimiter = ',')]
    pub channels: Option<Vec<ChannelArg>>,
    /// Descriptor per channel: das (64-bin amplitude spectrum), lb (6-bin log
    /// binning), ld (low-dimensional descriptor) or le:M (first M DAS bins)
    /// [default: lb; das for `terraind train`, `terrain-cluster select` and `terrain-lab selection`].
    #[arg(long, value_name = "KIND", value_parser = parse_features)]
    pub features: Option<FeatureKind>,
    /// Compression of the descriptor's values: none, log (ln(v + 0.001)) or
    /// log:FLOOR (ln(v + FLOOR), FLOOR finite and > 0); applies to DAS, LB,
    /// LE and the LD's norm and std [default: none; `terraind train`: log].
    #[arg(long, value_name = "C", value_parser = parse_compression)]
    pub compression: Option<Compression>,
    /// The DC (gravity) bin, DAS/LB/LE bin 0 of each channel: keep or drop
    /// [default: keep].
    #[arg(long, value_name = "KEEP|DROP", value_parser = parse_dc)]
    pub dc: Option<DcBin>,
    /// Wheel features: on appends the eight per-window wheel-service
    /// features (mean |current| left/right, current sd, mean |velocity|
    /// left/right, turn, speed, current per speed; columns `wheel.*` after
    /// the IMU columns), which need wheel data (BorealTC `pro_XX.csv`, a
    /// `.wheel.csv` beside a CSV file) [default: off].
    #[arg(long, value_enum, value_name = "ON|OFF")]
    pub wheel: Option<WheelArg>,
    /// With --wheel on: a window without a wheel reading of its own uses the
    /// latest earlier one up to this age; older, the estimate is degraded.
    #[arg(long, value_name = "MS", default_value_t = terrain_dsp::DEFAULT_MAX_AGE_MS)]
    pub wheel_max_age_ms: f64,
    /// Samples per window.
    #[arg(long, default_value_t = 128)]
    pub window: usize,
    /// Samples between window starts.
    #[arg(long, default_value_t = 100)]
    pub hop: usize,
    /// Nominal IMU sample rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub sample_rate: f64,
}

impl FeatureOpts {
    /// The validated feature configuration (LB when `--features` is not given).
    pub fn config(&self) -> Result<FeatureConfig> {
        self.config_or(FeatureKind::Lb)
    }

    /// The validated feature configuration: the feature file, or the flags
    /// with `kind` when `--features` is not given.
    pub fn config_or(&self, kind: FeatureKind) -> Result<FeatureConfig> {
        self.config_with(&FeatureDefaults::raw(kind))
    }

    /// The validated feature configuration: the feature file, or the flags
    /// with `defaults` for those not given.
    pub fn config_with(&self, defaults: &FeatureDefaults) -> Result<FeatureConfig> {
        if let Some(path) = &self.feature_config {
            return Ok(FeatureConfig::read_toml(path)?);
        }
        let features = self.features.unwrap_or(defaults.features);
        let dc = match (self.dc, features) {
            (Some(dc), _) => dc,
            (None, FeatureKind::Ld) => DcBin::Keep,
            (None, _) => defaults.dc,
        };
        let c = FeatureConfig {
            window: self.window,
            hop: self.hop,
            sample_rate_hz: self.sample_rate,
            channels: match &self.channels {
                Some(list) => channels_of(list)?,
                None => defaults.channels.clone(),
            },
            features,
            compression: self.compression.unwrap_or(defaults.compression),
            dc,
            wheel: (self.wheel == Some(WheelArg::On)).then_some(WheelFeatureParams {
                max_age_ms: self.wheel_max_age_ms,
            }),
            ..FeatureConfig::default()
        };
        c.validate().context(
            "feature options (--channels, --features, --compression, --dc, --wheel, --wheel-max-age-ms, --window, --hop, --sample-rate)",
        )?;
        Ok(c)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        feature: FeatureOpts,
    }

    fn config(args: &[&str]) -> Result<FeatureConfig> {
        let cli = Cli::try_parse_from(std::iter::once("t").chain(args.iter().copied()))?;
        cli.feature.config()
    }

    #[test]
    fn the_flags_give_what_the_library_parses_from_the_same_names() {
        for (channels, features) in [
            ("az", "lb"),
            ("all", "lb"),
            ("az,gz", "le:8"),
            ("wx,amag", "das"),
            ("ay", "ld"),
        ] {
            let got = config(&["--channels", channels, "--features", features]).unwrap();
            let want = FeatureConfig::from_names(channels, features, 128, 100, 100.0).unwrap();
            assert_eq!(got, want, "--channels {channels} --features {features}");
        }
        assert_eq!(
            config(&[]).unwrap(),
            FeatureConfig::from_names("az", "lb", 128, 100, 100.0).unwrap()
        );
    }

    #[test]
    fn compression_and_dc_reach_the_config() {
        let c = config(&[
            "--channels",
            "all",
            "--compression",
            "log:0.01",
            "--dc",
            "drop",
        ])
        .unwrap();
        assert_eq!(c.compression, Compression::Log { floor: 0.01 });
        assert_eq!(c.dc, DcBin::Drop);
        assert_eq!(c.dim(), 6 * 5);
        assert_eq!(c.column_names()[0], "ax.loglb1");
        assert_eq!(
            config(&["--compression", "log"]).unwrap().compression,
            Compression::LOG
        );
        // A command's own defaults apply where no flag is given, and a flag
        // overrides them; the LD has no DC bin to drop by default.
        let defaults = FeatureDefaults {
            channels: Channel::SIX_AXES.to_vec(),
            features: FeatureKind::Das,
            compression: Compression::LOG,
            dc: DcBin::Drop,
        };
        let with = |args: &[&str]| {
            let cli =
                Cli::try_parse_from(std::iter::once("t").chain(args.iter().copied())).unwrap();
            cli.feature.config_with(&defaults).unwrap()
        };
        let c = with(&[]);
        assert_eq!(
            (c.channels.len(), c.features, c.compression, c.dc),
            (6, FeatureKind::Das, Compression::LOG, DcBin::Drop)
        );
        let c = with(&["--channels", "az", "--compression", "none", "--dc", "keep"]);
        assert_eq!(
            (c.channels, c.compression, c.dc),
            (vec![Channel::Az], Compression::None, DcBin::Keep)
        );
        assert_eq!(with(&["--features", "ld"]).dc, DcBin::Keep);
    }

    #[test]
    fn wheel_flag_appends_the_wheel_features() {
        let c = config(&["--channels", "all", "--wheel", "on"]).unwrap();
        assert_eq!(c.wheel, Some(WheelFeatureParams::default()));
        assert_eq!(
            (c.dim(), c.column_names()[36].as_str()),
            (44, "wheel.cur_l")
        );
        let c = config(&["--wheel", "on", "--wheel-max-age-ms", "250"]).unwrap();
        assert_eq!(c.wheel, Some(WheelFeatureParams { max_age_ms: 250.0 }));
        assert_eq!(config(&["--wheel", "off"]).unwrap().wheel, None);
        assert_eq!(config(&[]).unwrap().wheel, None);
        let e = config(&["--wheel", "on", "--wheel-max-age-ms=-5"]).unwrap_err();
        assert!(format!("{e:#}").contains("max_age_ms"), "{e:#}");
        let e = config(&["--wheel", "yes"]).unwrap_err().to_string();
        assert!(e.contains("--wheel") && e.contains("yes"), "{e}");
    }

    #[test]
    fn bad_values_name_the_flag_and_the_value() {
        let e = config(&["--channels", "az,bz"]).unwrap_err().to_string();
        assert!(e.contains("--channels") && e.contains("bz"), "{e}");
        let e = config(&["--channels", "az,all"]).unwrap_err().to_string();
        assert!(e.contains("`all`") && e.contains("2 channels"), "{e}");
        let e = config(&["--features", "le:x"]).unwrap_err().to_string();
        assert!(e.contains("--features") && e.contains("le:x"), "{e}");
        let e = config(&["--window", "127"]).unwrap_err();
        assert!(format!("{e:#}").contains("window"), "{e:#}");
        let e = config(&["--compression", "log:0"]).unwrap_err().to_string();
        assert!(e.contains("--compression") && e.contains("log:0"), "{e}");
        let e = config(&["--dc", "remove"]).unwrap_err().to_string();
        assert!(e.contains("--dc") && e.contains("remove"), "{e}");
        let e = config(&["--features", "ld", "--dc", "drop"]).unwrap_err();
        assert!(format!("{e:#}").contains("no DC bin"), "{e:#}");
        let e = config(&["--feature-config", "f.toml", "--compression", "log"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot be used with"), "{e}");
        let e = config(&["--feature-config", "f.toml", "--channels", "az"])
            .unwrap_err()
            .to_string();
        assert!(e.contains("cannot be used with"), "{e}");
    }
}
