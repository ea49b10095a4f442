//! Feature stacks over several channels with named columns, and the streaming
//! pipeline framer → features.
//!
//! A [`FeatureConfig`] says which channels are framed and which descriptor is
//! computed per channel; the output vector is channel-major: for channels
//! `[az, ax]` and LB it is `az.lb0 … az.lb5, ax.lb0 … ax.lb5`. The same config is
//! stored in model files, so the daemon, replay, training and clustering compute
//! identical columns.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::amplitude_spectrum::AmplitudeSpectrum;
use crate::channel::{Channel, ImuReading};
use crate::error::{DspError, invalid};
use crate::framer::{Framer, FramerParams, PushOutcome};
use crate::log_binning::LogBinning;
use crate::log_compression::{Compression, DcBin};
use crate::low_dimensional::{LD_LEN, LD_NAMES, LowDimensionalDescriptor};
use crate::low_energy::LowEnergy;
use crate::wheel_features::{
    WHEEL_FEATURE_LEN, WHEEL_FEATURE_NAMES, WheelFeatureParams, WheelWindow, wheel_features,
};
use crate::wheel_track::{WheelCounters, WheelFault, WheelReading, WheelTrack};

/// The per-channel descriptor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum FeatureKind {
    /// The M/2-bin amplitude spectrum (`das0 … das63`).
    Das,
    /// The 6-bin log binning of the DAS (`lb0 … lb5`).
    Lb,
    /// The low-dimensional descriptor (`ld.zc, ld.r1, ld.norm, ld.min, ld.max, ld.std`).
    Ld,
    /// The first m DAS bins (`le0 … le{m−1}`), written `le:M`.
    Le(usize),
}

impl fmt::Display for FeatureKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FeatureKind::Das => f.write_str("das"),
            FeatureKind::Lb => f.write_str("lb"),
            FeatureKind::Ld => f.write_str("ld"),
            FeatureKind::Le(m) => write!(f, "le:{m}"),
        }
    }
}

impl FromStr for FeatureKind {
    type Err = DspError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let unknown = || DspError::UnknownName {
            what: "feature kind",
            value: s.to_string(),
            expected: "das, lb, ld, le:M (M ≥ 1)",
        };
        match s {
            "das" => Ok(FeatureKind::Das),
            "lb" => Ok(FeatureKind::Lb),
            "ld" => Ok(FeatureKind::Ld),
            _ => {
                let m = s.strip_prefix("le:").ok_or_else(unknown)?;
                let m: usize = m.parse().map_err(|_| unknown())?;
                Ok(FeatureKind::Le(m))
            }
        }
    }
}

impl TryFrom<String> for FeatureKind {
    type Error = DspError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<FeatureKind> for String {
    fn from(k: FeatureKind) -> String {
        k.to_string()
    }
}

/// Everything that determines the feature columns; see [`FeatureConfig::default`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FeatureConfig {
    /// Samples per window, M (default 128).
    pub window: usize,
    /// Samples between window starts (default 100).
    pub hop: usize,
    /// Nominal sample rate, Hz (default 100).
    pub sample_rate_hz: f64,
    /// A step longer than this many periods is a gap (default 1.5).
    pub gap_tolerance: f64,
    /// Channels, in column order (default `[az]`).
    pub channels: Vec<Channel>,
    /// Descriptor per channel (default LB).
    pub features: FeatureKind,
    /// The columns kept, as indices into the full channel-major stack
    /// ([`FeatureConfig::stack_column_names`]), in output order; `None` (the
    /// default) keeps every column. A feature selection run
    /// (`terrain-cluster select`) writes this, so that the daemon computes the
    /// whole stack once per window and keeps the chosen bands.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub columns: Option<Vec<usize>>,
    /// Compression of the descriptor's values (default none; see
    /// [`Compression`]). Log-compressed columns are named with a `log`
    /// prefix (`az.loglb0`, `az.ld.lognorm`). Absent in files written before
    /// it existed, which therefore mean the raw values.
    #[serde(default, skip_serializing_if = "Compression::is_none")]
    pub compression: Compression,
    /// The DC bin (DAS/LB/LE bin 0) of each channel: kept (the default) or
    /// dropped (see [`DcBin`]). The LD has no DC bin and takes only `keep`.
    #[serde(default, skip_serializing_if = "DcBin::is_keep")]
    pub dc: DcBin,
    /// The wheel feature family ([`crate::wheel_features`](mod@crate::wheel_features)): `None` (the
    /// default, and every file written before it existed) computes none;
    /// `Some` appends the [`WHEEL_FEATURE_NAMES`] columns after the IMU
    /// columns, and the model then needs wheel-service data. With it,
    /// `columns = []` keeps no IMU column (wheel features alone).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wheel: Option<WheelFeatureParams>,
}

impl Default for FeatureConfig {
    fn default() -> Self {
        let f = FramerParams::default();
        FeatureConfig {
            window: f.window,
            hop: f.hop,
            sample_rate_hz: f.sample_rate_hz,
            gap_tolerance: f.gap_tolerance,
            channels: f.channels,
            features: FeatureKind::Lb,
            columns: None,
            compression: Compression::None,
            dc: DcBin::Keep,
            wheel: None,
        }
    }
}

impl FeatureConfig {
    /// The largest feature stack, columns (channels × values per channel; see
    /// docs/limits.md). Classifiers hold d×d covariances (128 MB at this
    /// bound); the default LB stack of six axes has 36 columns and the DAS of
    /// seven channels at a 1024-sample window 3584.
    pub const MAX_DIM: usize = 4096;

    /// The framer parameters of this configuration.
    pub fn framer_params(&self) -> FramerParams {
        FramerParams {
            window: self.window,
            hop: self.hop,
            sample_rate_hz: self.sample_rate_hz,
            channels: self.channels.clone(),
            gap_tolerance: self.gap_tolerance,
        }
    }

    /// The configuration the command-line flags `--channels`, `--features`,
    /// `--window`, `--hop` and `--sample-rate` describe (every tool that
    /// computes features takes these flags), validated; other fields default.
    ///
    /// ```
    /// use terrain_dsp::FeatureConfig;
    /// let c = FeatureConfig::from_names("az,gz", "le:8", 128, 100, 100.0)?;
    /// assert_eq!(c.column_names()[8], "gz.le0");
    /// # Ok::<(), terrain_dsp::DspError>(())
    /// ```
    pub fn from_names(
        channels: &str,
        features: &str,
        window: usize,
        hop: usize,
        sample_rate_hz: f64,
    ) -> Result<Self, DspError> {
        let c = FeatureConfig {
            window,
            hop,
            sample_rate_hz,
            channels: Channel::parse_list(channels)?,
            features: features.parse()?,
            ..FeatureConfig::default()
        };
        c.validate()?;
        Ok(c)
    }

    /// Checks every field, including that the descriptor fits the window,
    /// that the stack has at most [`FeatureConfig::MAX_DIM`] columns and
    /// that the kept columns exist, are distinct and are not empty. Allocates
    /// nothing larger than the bounded stack.
    pub fn validate(&self) -> Result<(), DspError> {
        // Also rejects a channel listed twice, and bounds the window.
        self.framer_params().validate()?;
        if self.features != FeatureKind::Ld && !self.window.is_multiple_of(2) {
            return Err(invalid(
                "window",
                self.window,
                "spectral features need an even window",
            ));
        }
        match self.features {
            FeatureKind::Lb => LogBinning::new(self.window / 2).map(|_| ()),
            FeatureKind::Le(m) => LowEnergy::new(m, self.window / 2).map(|_| ()),
            FeatureKind::Das | FeatureKind::Ld => Ok(()),
        }?;
        self.compression.validate()?;
        if self.dc == DcBin::Drop {
            if self.features == FeatureKind::Ld {
                return Err(invalid(
                    "dc",
                    "drop",
                    "the LD is computed on the raw window and has no DC bin; use dc = keep",
                ));
            }
            if self.descriptor_len() < 2 {
                return Err(invalid(
                    "dc",
                    format!("drop with {}", self.features),
                    "dropping the DC bin would leave no column per channel",
                ));
            }
        }
        let stack = self.stack_dim();
        if stack > Self::MAX_DIM {
            return Err(invalid(
                "features",
                format!(
                    "{} on {} channels ({stack} columns)",
                    self.features,
                    self.channels.len()
                ),
                "the feature stack (channels × values per channel) must have at most 4096 columns",
            ));
        }
        if let Some(cols) = &self.columns {
            if cols.is_empty() && self.wheel.is_none() {
                return Err(invalid(
                    "columns",
                    "[]",
                    "keep at least one column (no IMU column needs wheel features)",
                ));
            }
            let mut seen = vec![false; stack];
            for &c in cols {
                match seen.get_mut(c) {
                    None => {
                        return Err(invalid(
                            "columns",
                            c,
                            "column index beyond the feature stack (channels × values per channel)",
                        ));
                    }
                    Some(true) => return Err(invalid("columns", c, "column listed twice")),
                    Some(s) => *s = true,
                }
            }
        }
        if let Some(w) = &self.wheel {
            w.validate()?;
        }
        Ok(())
    }

    /// Whether the columns include wheel features (the model needs
    /// wheel-service data).
    pub fn needs_wheel(&self) -> bool {
        self.wheel.is_some()
    }

    /// Values per channel: the descriptor's, less the DC bin when it is
    /// dropped.
    pub fn per_channel(&self) -> usize {
        self.descriptor_len().saturating_sub(self.dc.skip())
    }

    /// Values of the descriptor of one channel, DC bin included.
    pub fn descriptor_len(&self) -> usize {
        match self.features {
            FeatureKind::Das => self.window / 2,
            FeatureKind::Lb => {
                // bins = 1 + log2(window/4); valid configs only.
                1 + (self.window / 4).max(1).trailing_zeros() as usize
            }
            FeatureKind::Ld => LD_LEN,
            FeatureKind::Le(m) => m,
        }
    }

    /// Dimension of the full stack, channels × per-channel values.
    pub fn stack_dim(&self) -> usize {
        self.channels.len() * self.per_channel()
    }

    /// IMU columns of the output: the kept columns, or the full stack.
    pub fn imu_dim(&self) -> usize {
        self.columns.as_ref().map_or(self.stack_dim(), Vec::len)
    }

    /// Wheel columns of the output (after the IMU ones): 8 or 0.
    pub fn wheel_dim(&self) -> usize {
        if self.wheel.is_some() {
            WHEEL_FEATURE_LEN
        } else {
            0
        }
    }

    /// Output feature dimension: the IMU columns, then the wheel columns.
    pub fn dim(&self) -> usize {
        self.imu_dim() + self.wheel_dim()
    }

    /// Output column names: the kept columns of
    /// [`stack_column_names`](Self::stack_column_names), in order, then the
    /// wheel features' ([`WHEEL_FEATURE_NAMES`]) if any.
    pub fn column_names(&self) -> Vec<String> {
        let all = self.stack_column_names();
        let mut names = match &self.columns {
            None => all,
            Some(cols) => cols
                .iter()
                .map(|&c| all.get(c).cloned().unwrap_or_else(|| format!("column{c}")))
                .collect(),
        };
        if self.wheel.is_some() {
            names.extend(WHEEL_FEATURE_NAMES.iter().map(|n| n.to_string()));
        }
        names
    }

    /// The channels comma-separated, as `--channels` takes them (`az,ax`).
    pub fn channel_list(&self) -> String {
        self.channels
            .iter()
            .map(|c| c.name())
            .collect::<Vec<_>>()
            .join(",")
    }

    /// Names of the full stack, channel-major (`az.lb0 … az.lb5, ax.lb0 …`).
    /// Log-compressed values carry a `log` prefix (`az.loglb0`,
    /// `az.ld.lognorm`); with the DC bin dropped a channel's names start at
    /// bin 1 (`az.lb1`), so a name always says which bin it is.
    pub fn stack_column_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.stack_dim());
        let log = self.compression.prefix();
        for c in &self.channels {
            match self.features {
                FeatureKind::Ld => names.extend(LD_NAMES.iter().enumerate().map(|(i, n)| {
                    let p = if LD_COMPRESSED[i] { log } else { "" };
                    format!("{c}.ld.{p}{n}")
                })),
                kind => {
                    let stem = match kind {
                        FeatureKind::Das => "das",
                        FeatureKind::Lb => "lb",
                        _ => "le",
                    };
                    names.extend(
                        (self.dc.skip()..self.descriptor_len())
                            .map(|j| format!("{c}.{log}{stem}{j}")),
                    );
                }
            }
        }
        names
    }
}

/// Which LD values are non-negative magnitudes that log compression applies
/// to (`norm`, `std`; see [`Compression`]), in [`LD_NAMES`] order.
pub const LD_COMPRESSED: [bool; LD_LEN] = [false, false, true, false, false, true];

/// Computes one window's feature vector from a framer's windows; planned once.
#[derive(Debug, Clone)]
pub struct FeatureExtractor {
    config: FeatureConfig,
    das: Option<AmplitudeSpectrum>,
    lb: Option<LogBinning>,
    le: Option<LowEnergy>,
    /// DAS of the current channel, for LB/LE.
    spectrum: Vec<f64>,
    /// The current channel's whole descriptor (DC bin included), before
    /// the DC bin is dropped and the values compressed.
    descriptor: Vec<f64>,
    /// The full stack when only some columns are kept (empty otherwise).
    stack: Vec<f64>,
}

impl FeatureExtractor {
    /// Validates `config` and plans the FFT and bin tables.
    pub fn new(config: FeatureConfig) -> Result<Self, DspError> {
        config.validate()?;
        let half = config.window / 2;
        let das = match config.features {
            FeatureKind::Ld => None,
            _ => Some(AmplitudeSpectrum::new(config.window)?),
        };
        let lb = match config.features {
            FeatureKind::Lb => Some(LogBinning::new(half)?),
            _ => None,
        };
        let le = match config.features {
            FeatureKind::Le(m) => Some(LowEnergy::new(m, half)?),
            _ => None,
        };
        let stack = match config.columns {
            Some(_) => vec![0.0; config.stack_dim()],
            None => Vec::new(),
        };
        Ok(FeatureExtractor {
            spectrum: vec![0.0; half],
            descriptor: vec![0.0; config.descriptor_len()],
            stack,
            das,
            lb,
            le,
            config,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FeatureConfig {
        &self.config
    }

    /// Dimension of what it computes: the IMU columns
    /// ([`FeatureConfig::imu_dim`]); the wheel columns come from the
    /// [`FeatureStream`], which holds the wheel readings.
    pub fn dim(&self) -> usize {
        self.config.imu_dim()
    }

    /// Features of the windows `windows[c]` (one slice per configured channel, in
    /// order), written into `out` (length [`FeatureExtractor::dim`]). No allocation.
    pub fn compute<'w>(
        &mut self,
        windows: impl IntoIterator<Item = &'w [f64]>,
        out: &mut [f64],
    ) -> Result<(), DspError> {
        crate::error::check_len("feature output", out.len(), self.dim())?;
        if self.config.columns.is_none() {
            return self.compute_stack(windows, out);
        }
        // The descriptors are per channel (an LB band needs the whole
        // spectrum), so the full stack is computed and the kept columns
        // gathered; the scratch stack was sized when planning, and taking it
        // out of `self` for the call moves no heap memory.
        let mut stack = std::mem::take(&mut self.stack);
        let result = self.compute_stack(windows, &mut stack);
        if let Some(cols) = &self.config.columns {
            // Indices were validated against the stack when planning.
            for (o, &c) in out.iter_mut().zip(cols) {
                *o = stack.get(c).copied().unwrap_or(f64::NAN);
            }
        }
        self.stack = stack;
        result
    }

    /// The full stack into `out` (length [`FeatureConfig::stack_dim`]).
    fn compute_stack<'w>(
        &mut self,
        windows: impl IntoIterator<Item = &'w [f64]>,
        out: &mut [f64],
    ) -> Result<(), DspError> {
        crate::error::check_len("feature stack", out.len(), self.config.stack_dim())?;
        let per = self.config.per_channel();
        let skip = self.config.dc.skip();
        let compression = self.config.compression;
        let desc = &mut self.descriptor;
        let mut n = 0;
        for (w, dst) in windows.into_iter().zip(out.chunks_exact_mut(per)) {
            n += 1;
            match (&mut self.das, self.config.features) {
                (Some(das), FeatureKind::Das) => das.compute(w, desc)?,
                (Some(das), FeatureKind::Lb) => {
                    das.compute(w, &mut self.spectrum)?;
                    if let Some(lb) = &self.lb {
                        lb.compute(&self.spectrum, desc)?;
                    }
                }
                (Some(das), FeatureKind::Le(_)) => {
                    das.compute(w, &mut self.spectrum)?;
                    if let Some(le) = &self.le {
                        le.compute(&self.spectrum, desc)?;
                    }
                }
                _ => LowDimensionalDescriptor.compute(w, desc)?,
            }
            // Drop the DC bin and compress: a map over the descriptor just
            // computed, into the planned output (no allocation).
            let kept = desc.get(skip..).unwrap_or_default();
            if self.config.features == FeatureKind::Ld {
                for ((o, &v), &log) in dst.iter_mut().zip(kept).zip(&LD_COMPRESSED) {
                    *o = if log { compression.apply(v) } else { v };
                }
            } else {
                for (o, &v) in dst.iter_mut().zip(kept) {
                    *o = compression.apply(v);
                }
            }
        }
        crate::error::check_len("channel windows", n, self.config.channels.len())
    }

    /// Features of the framer's latest window.
    pub fn compute_from(&mut self, framer: &Framer, out: &mut [f64]) -> Result<(), DspError> {
        let n = framer.params().channels.len();
        self.compute((0..n).map(|c| framer.window(c)), out)
    }
}

/// The streaming path of the features: a [`Framer`], a [`FeatureExtractor`]
/// and the [`WheelTrack`] of wheel-service readings, planned from one
/// [`FeatureConfig`]. Push readings (IMU with [`FeatureStream::push`], wheel
/// with [`FeatureStream::push_wheel`], in time order of arrival); when a
/// window completes, its features are in [`FeatureStream::features`]: the
/// IMU columns, then the wheel columns of the readings in its time span
/// ([`crate::wheel_features`](mod@crate::wheel_features)).
#[derive(Debug, Clone)]
pub struct FeatureStream {
    framer: Framer,
    extractor: FeatureExtractor,
    features: Vec<f64>,
    wheel: WheelTrack,
    wheel_window: Option<WheelWindow>,
}

impl FeatureStream {
    /// Plans the framer, the extractor and the wheel ring.
    pub fn new(config: FeatureConfig) -> Result<Self, DspError> {
        let framer = Framer::new(config.framer_params())?;
        // The ring covers two windows of wheel readings at up to 200 Hz, the
        // fastest wheel service DESIGN.md expects (5–100 Hz) with slack; the
        // fallback needs only the latest one before a window's end.
        let window_ns = config.window as f64 / config.sample_rate_hz * 1e9;
        let span = if window_ns.is_finite() {
            (2.0 * window_ns).min(u64::MAX as f64) as u64
        } else {
            u64::MAX
        };
        let wheel = WheelTrack::with_capacity(WheelTrack::capacity_for(span, 200.0));
        let extractor = FeatureExtractor::new(config)?;
        Ok(FeatureStream {
            features: vec![0.0; extractor.config().dim()],
            framer,
            extractor,
            wheel,
            wheel_window: None,
        })
    }

    /// Adds one reading; when `window_ready`, the window's features are computed.
    pub fn push(&mut self, r: &ImuReading) -> Result<PushOutcome, DspError> {
        let out = self.framer.push(r);
        if out.window_ready {
            let imu = self.extractor.dim();
            let (head, tail) = self.features.split_at_mut(imu);
            self.extractor.compute_from(&self.framer, head)?;
            if let (Some(params), Ok(tail)) = (
                &self.extractor.config().wheel,
                <&mut [f64; WHEEL_FEATURE_LEN]>::try_from(tail),
            ) {
                self.wheel_window = Some(wheel_features(
                    &self.wheel,
                    self.framer.window_start_ns(),
                    self.framer.window_end_ns(),
                    params,
                    tail,
                ));
            }
        }
        Ok(out)
    }

    /// Offers one wheel-service reading (any time between IMU readings). It
    /// is checked and kept for the windows it falls in. Does not allocate.
    ///
    /// # Errors
    ///
    /// The [`WheelFault`] it was refused for (counted in
    /// [`FeatureStream::wheel_counters`]); the IMU path is untouched.
    pub fn push_wheel(&mut self, w: &WheelReading) -> Result<(), WheelFault> {
        self.wheel.push(w)
    }

    /// The wheel readings' counters.
    pub fn wheel_counters(&self) -> WheelCounters {
        self.wheel.counters()
    }

    /// How the latest window's wheel features were found (`None` without
    /// wheel features or before the first window).
    pub fn wheel_window(&self) -> Option<WheelWindow> {
        self.wheel_window
    }

    /// Forgets the wheel readings (a new source); the counters stay.
    pub fn clear_wheel(&mut self) {
        self.wheel.clear();
    }

    /// Features of the latest complete window.
    pub fn features(&self) -> &[f64] {
        &self.features
    }

    /// The framer (window times, reset count).
    pub fn framer(&self) -> &Framer {
        &self.framer
    }

    /// Mutable framer, to reset it when the source changes.
    pub fn framer_mut(&mut self) -> &mut Framer {
        &mut self.framer
    }

    /// The configuration.
    pub fn config(&self) -> &FeatureConfig {
        self.extractor.config()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oracle;

    #[test]
    fn kinds_parse_and_print() {
        for k in [
            FeatureKind::Das,
            FeatureKind::Lb,
            FeatureKind::Ld,
            FeatureKind::Le(6),
        ] {
            assert_eq!(k.to_string().parse::<FeatureKind>().unwrap(), k);
        }
        for bad in ["le", "le:", "le:x", "mfcc", "LB"] {
            assert!(bad.parse::<FeatureKind>().is_err(), "{bad}");
        }
    }

    #[test]
    fn names_and_dims() {
        let c = FeatureConfig {
            channels: vec![Channel::Az, Channel::Ax],
            ..FeatureConfig::default()
        };
        let names = c.column_names();
        assert_eq!(names.len(), 12);
        assert_eq!(names[0], "az.lb0");
        assert_eq!(names[6], "ax.lb0");
        for (k, per) in [
            (FeatureKind::Das, 64),
            (FeatureKind::Lb, 6),
            (FeatureKind::Ld, 6),
            (FeatureKind::Le(8), 8),
        ] {
            let c = FeatureConfig {
                features: k,
                ..FeatureConfig::default()
            };
            assert_eq!(c.per_channel(), per, "{k}");
            assert_eq!(c.column_names().len(), per);
            assert_eq!(FeatureExtractor::new(c).unwrap().dim(), per);
        }
        let c = FeatureConfig {
            window: 256,
            ..FeatureConfig::default()
        };
        assert_eq!(c.per_channel(), 7);
        assert_eq!(LogBinning::new(128).unwrap().bins(), 7);
    }

    #[test]
    fn kept_columns_are_the_stack_gathered() {
        let full = FeatureConfig {
            channels: vec![Channel::Az, Channel::Gx],
            features: FeatureKind::Das,
            ..FeatureConfig::default()
        };
        let cols = vec![100, 0, 63, 64, 7];
        let kept = FeatureConfig {
            columns: Some(cols.clone()),
            ..full.clone()
        };
        assert_eq!(kept.dim(), 5);
        assert_eq!(kept.stack_dim(), 128);
        assert_eq!(
            kept.column_names(),
            ["gx.das36", "az.das0", "az.das63", "gx.das0", "az.das7"]
        );
        let az: Vec<f64> = (0..128)
            .map(|i| (i as f64 * 0.3).sin() + 0.01 * i as f64)
            .collect();
        let gx: Vec<f64> = (0..128).map(|i| (i as f64 * 1.1).cos()).collect();
        let mut all = vec![0.0; 128];
        FeatureExtractor::new(full)
            .unwrap()
            .compute([az.as_slice(), gx.as_slice()], &mut all)
            .unwrap();
        let mut out = vec![0.0; 5];
        let mut ex = FeatureExtractor::new(kept).unwrap();
        ex.compute([az.as_slice(), gx.as_slice()], &mut out)
            .unwrap();
        let want: Vec<f64> = cols.iter().map(|&c| all[c]).collect();
        assert_eq!(out, want);
        // The output length is the kept columns', not the stack's.
        assert!(
            ex.compute([az.as_slice(), gx.as_slice()], &mut all)
                .is_err()
        );
    }

    #[test]
    fn from_names_parses_the_flags() {
        let c = FeatureConfig::from_names("az,gz", "das", 128, 50, 200.0).unwrap();
        assert_eq!(c.channels, [Channel::Az, Channel::Gz]);
        assert_eq!((c.hop, c.sample_rate_hz, c.dim()), (50, 200.0, 128));
        assert!(FeatureConfig::from_names("az,zz", "lb", 128, 100, 100.0).is_err());
        assert!(FeatureConfig::from_names("az", "mfcc", 128, 100, 100.0).is_err());
        assert!(FeatureConfig::from_names("az", "lb", 127, 100, 100.0).is_err());
    }

    #[test]
    fn configs_are_validated() {
        let dup = FeatureConfig {
            channels: vec![Channel::Az, Channel::Az],
            ..FeatureConfig::default()
        };
        assert!(dup.validate().is_err());
        let odd = FeatureConfig {
            window: 127,
            ..FeatureConfig::default()
        };
        assert!(odd.validate().is_err());
        let lb_bad = FeatureConfig {
            window: 96,
            ..FeatureConfig::default()
        };
        assert!(lb_bad.validate().is_err());
        let le_bad = FeatureConfig {
            features: FeatureKind::Le(65),
            ..FeatureConfig::default()
        };
        assert!(le_bad.validate().is_err());
        let ld_odd = FeatureConfig {
            window: 127,
            features: FeatureKind::Ld,
            ..FeatureConfig::default()
        };
        assert!(ld_odd.validate().is_ok());
    }

    #[test]
    fn limits_are_enforced() {
        let field_of = |c: &FeatureConfig| match c.validate() {
            Err(DspError::Check(terrain_math::CheckError::InvalidParam { field, .. })) => {
                Some(field)
            }
            _ => None,
        };
        // Issue #15: `--features le:64 --window 1000000000000` aborted
        // allocating; 2^62 with `ld` overflowed the ring's capacity.
        for (features, window) in [
            (FeatureKind::Le(64), 1_000_000_000_000usize),
            (FeatureKind::Le(6), 1 << 62),
            (FeatureKind::Ld, (1 << 62) + 1),
            (FeatureKind::Das, 100_000_000),
        ] {
            let c = FeatureConfig {
                window,
                features,
                ..FeatureConfig::default()
            };
            assert_eq!(field_of(&c), Some("window"), "{features} {window}");
            assert!(FeatureStream::new(c).is_err());
        }
        let config = |channels: &str, features: &str, window| FeatureConfig {
            window,
            hop: 100,
            channels: Channel::parse_list(channels).unwrap(),
            features: features.parse().unwrap(),
            ..FeatureConfig::default()
        };
        let seven = "ax,ay,az,gx,gy,gz,amag";
        // The longest window with a spectral descriptor: fine.
        let long = config("az", "le:64", FramerParams::MAX_WINDOW);
        assert_eq!(field_of(&long), None);
        assert!(FeatureStream::new(long).is_ok());
        // The stack bound: 4096 columns pass, 4097 … do not.
        assert_eq!(
            field_of(&config("az", "das", 2 * FeatureConfig::MAX_DIM)),
            None
        );
        assert_eq!(field_of(&config(seven, "das", 1024)), None);
        let wide = config("az,ax", "das", 2 * FeatureConfig::MAX_DIM);
        assert_eq!(wide.stack_dim(), 2 * FeatureConfig::MAX_DIM);
        assert_eq!(field_of(&wide), Some("features"));
        let e = wide.validate().unwrap_err().to_string();
        assert!(
            e.contains("das on 2 channels (8192 columns)")
                && e.contains(&format!("at most {} columns", FeatureConfig::MAX_DIM)),
            "{e}"
        );
        assert_eq!(
            field_of(&config("az,ax,ay", "le:1500", 4096)),
            Some("features")
        );
        // Checked before the kept columns are (their table is stack-sized).
        let kept = FeatureConfig {
            columns: Some(vec![0]),
            ..config("az,ax", "das", 2 * FeatureConfig::MAX_DIM)
        };
        assert_eq!(field_of(&kept), Some("features"));
    }

    #[test]
    fn json_round_trip() {
        let c = FeatureConfig {
            features: FeatureKind::Le(16),
            channels: vec![Channel::Gz, Channel::Amag],
            ..FeatureConfig::default()
        };
        let s = serde_json::to_string(&c).unwrap();
        assert!(s.contains("\"le:16\""), "{s}");
        assert_eq!(serde_json::from_str::<FeatureConfig>(&s).unwrap(), c);
        assert!(serde_json::from_str::<FeatureConfig>(&s.replace("le:16", "le:0x")).is_err());
        // No `columns` key when every column is kept: model files written
        // before column selection existed read and hash the same.
        assert!(!s.contains("columns"), "{s}");
    }

    /// Two test windows with a DC offset (gravity on `az`) and vibration.
    fn test_windows(shift: f64) -> (Vec<f64>, Vec<f64>) {
        let az = (0..128)
            .map(|i| 9.81 + (i as f64 * 0.3 + shift).sin() + 0.2 * (i as f64 * 2.1).cos())
            .collect();
        let gx = (0..128)
            .map(|i| 0.05 * (i as f64 * 1.1 + shift).cos())
            .collect();
        (az, gx)
    }

    #[test]
    fn log_and_dc_drop_equal_the_oracle() {
        let (az, gx) = test_windows(0.4);
        let floor = 0.05;
        for kind in [
            FeatureKind::Das,
            FeatureKind::Lb,
            FeatureKind::Le(8),
            FeatureKind::Ld,
        ] {
            // The straightforward computation: the oracle's descriptor of
            // each channel, its DC bin dropped, then ln(v + floor) per value.
            let descriptor = |w: &[f64]| -> Vec<f64> {
                let das = oracle::amplitude_spectrum(w);
                match kind {
                    FeatureKind::Das => das,
                    FeatureKind::Lb => oracle::log_binning_64(&das),
                    FeatureKind::Le(m) => das[..m].to_vec(),
                    FeatureKind::Ld => {
                        let mut v = vec![0.0; LD_LEN];
                        LowDimensionalDescriptor.compute(w, &mut v).unwrap();
                        v
                    }
                }
            };
            let drops: &[DcBin] = if kind == FeatureKind::Ld {
                &[DcBin::Keep]
            } else {
                &[DcBin::Keep, DcBin::Drop]
            };
            for &dc in drops {
                let config = FeatureConfig {
                    channels: vec![Channel::Az, Channel::Gx],
                    features: kind,
                    compression: Compression::Log { floor },
                    dc,
                    ..FeatureConfig::default()
                };
                let mut expect = vec![];
                for w in [&az, &gx] {
                    for (i, v) in descriptor(w).into_iter().enumerate().skip(dc.skip()) {
                        let log = kind != FeatureKind::Ld || LD_COMPRESSED[i];
                        expect.push(if log { (v + floor).ln() } else { v });
                    }
                }
                let mut ex = FeatureExtractor::new(config.clone()).unwrap();
                let mut got = vec![0.0; ex.dim()];
                ex.compute([az.as_slice(), gx.as_slice()], &mut got)
                    .unwrap();
                assert_eq!(got.len(), expect.len(), "{kind} {dc}");
                for (j, (a, b)) in got.iter().zip(&expect).enumerate() {
                    assert!(
                        (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                        "{kind} {dc} column {j}: {a} vs {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn dc_drop_removes_exactly_the_dc_column() {
        let (az, gx) = test_windows(1.0);
        for (kind, compression) in [
            (FeatureKind::Das, Compression::None),
            (FeatureKind::Lb, Compression::None),
            (FeatureKind::Lb, Compression::LOG),
            (FeatureKind::Le(16), Compression::LOG),
        ] {
            let keep = FeatureConfig {
                channels: vec![Channel::Az, Channel::Gx],
                features: kind,
                compression,
                ..FeatureConfig::default()
            };
            let drop = FeatureConfig {
                dc: DcBin::Drop,
                ..keep.clone()
            };
            let per = keep.per_channel();
            assert_eq!(drop.per_channel(), per - 1);
            let run = |c: &FeatureConfig| {
                let mut ex = FeatureExtractor::new(c.clone()).unwrap();
                let mut v = vec![0.0; ex.dim()];
                ex.compute([az.as_slice(), gx.as_slice()], &mut v).unwrap();
                v
            };
            let (all, kept) = (run(&keep), run(&drop));
            let names = keep.column_names();
            // Everything but column 0 of each channel, in order, by name and value.
            let want: Vec<usize> = (0..2 * per).filter(|j| j % per != 0).collect();
            assert_eq!(
                drop.column_names(),
                want.iter().map(|&j| names[j].clone()).collect::<Vec<_>>(),
                "{kind}"
            );
            assert_eq!(
                kept,
                want.iter().map(|&j| all[j]).collect::<Vec<_>>(),
                "{kind}"
            );
            let stem = match kind {
                FeatureKind::Das => "das",
                FeatureKind::Lb => "lb",
                _ => "le",
            };
            let p = compression.prefix();
            assert_eq!(names[0], format!("az.{p}{stem}0"));
            assert_eq!(drop.column_names()[0], format!("az.{p}{stem}1"));
        }
        let e = FeatureConfig {
            features: FeatureKind::Ld,
            dc: DcBin::Drop,
            ..FeatureConfig::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("dc") && e.contains("no DC bin"), "{e}");
        let e = FeatureConfig {
            features: FeatureKind::Le(1),
            dc: DcBin::Drop,
            ..FeatureConfig::default()
        }
        .validate()
        .unwrap_err()
        .to_string();
        assert!(e.contains("le:1"), "{e}");
    }

    #[test]
    fn names_show_the_compression() {
        let c = |features: &str, compression| FeatureConfig {
            features: features.parse().unwrap(),
            compression,
            ..FeatureConfig::default()
        };
        assert_eq!(c("lb", Compression::LOG).column_names()[5], "az.loglb5");
        assert_eq!(c("das", Compression::LOG).column_names()[9], "az.logdas9");
        assert_eq!(c("le:4", Compression::LOG).column_names()[3], "az.logle3");
        assert_eq!(
            c("ld", Compression::LOG).column_names(),
            [
                "az.ld.zc",
                "az.ld.r1",
                "az.ld.lognorm",
                "az.ld.min",
                "az.ld.max",
                "az.ld.logstd"
            ]
        );
        assert_eq!(c("lb", Compression::None).column_names()[5], "az.lb5");
        let bad = c("lb", Compression::Log { floor: -1.0 });
        assert!(bad.validate().is_err());
        assert!(FeatureExtractor::new(bad).is_err());
    }

    #[test]
    fn compression_and_dc_round_trip_and_old_json_reads_as_raw() {
        let c = FeatureConfig {
            channels: Channel::SIX_AXES.to_vec(),
            compression: Compression::Log { floor: 2.5e-4 },
            dc: DcBin::Drop,
            ..FeatureConfig::default()
        };
        let s = serde_json::to_string(&c).unwrap();
        assert!(
            s.contains(r#""compression":"log:0.00025""#) && s.contains(r#""dc":"drop""#),
            "{s}"
        );
        assert_eq!(serde_json::from_str::<FeatureConfig>(&s).unwrap(), c);
        // A file written before the fields existed: the raw values, DC kept,
        // and it serialises back to the same text.
        let old = r#"{"window":128,"hop":100,"sample_rate_hz":100.0,"gap_tolerance":1.5,"channels":["az"],"features":"lb"}"#;
        let back: FeatureConfig = serde_json::from_str(old).unwrap();
        assert_eq!(back, FeatureConfig::default());
        assert_eq!(serde_json::to_string(&back).unwrap(), old);
        for bad in [r#""log:0""#, r#""log:x""#] {
            let t = s.replace(r#""log:0.00025""#, bad);
            assert!(serde_json::from_str::<FeatureConfig>(&t).is_err(), "{t}");
        }
        let t = s.replace(r#""dc":"drop""#, r#""dc":"remove""#);
        assert!(serde_json::from_str::<FeatureConfig>(&t).is_err());
    }

    proptest::proptest! {
        /// Each log-compressed column is a monotone function of the same raw
        /// column: two windows order the same way before and after.
        #[test]
        fn log_columns_are_monotone_in_each_raw_column(
            a in proptest::collection::vec(-20.0f64..20.0, 128),
            b in proptest::collection::vec(-20.0f64..20.0, 128),
            floor in 1e-6f64..1.0,
            kind in proptest::sample::select(vec![FeatureKind::Das, FeatureKind::Lb, FeatureKind::Le(8), FeatureKind::Ld]),
        ) {
            let raw = FeatureConfig { features: kind, ..FeatureConfig::default() };
            let log = FeatureConfig { compression: Compression::Log { floor }, ..raw.clone() };
            let f = |c: &FeatureConfig, w: &[f64]| {
                let mut ex = FeatureExtractor::new(c.clone()).unwrap();
                let mut v = vec![0.0; ex.dim()];
                ex.compute([w], &mut v).unwrap();
                v
            };
            let (ra, rb, la, lb) = (f(&raw, &a), f(&raw, &b), f(&log, &a), f(&log, &b));
            for j in 0..ra.len() {
                proptest::prop_assert!(la[j].is_finite());
                if ra[j] < rb[j] {
                    proptest::prop_assert!(la[j] <= lb[j], "column {}", j);
                } else if ra[j] > rb[j] {
                    proptest::prop_assert!(la[j] >= lb[j], "column {}", j);
                }
            }
        }
    }

    #[test]
    fn wheel_columns_follow_the_imu_columns() {
        let c = FeatureConfig {
            channels: vec![Channel::Az, Channel::Ax],
            wheel: Some(WheelFeatureParams::default()),
            ..FeatureConfig::default()
        };
        assert_eq!((c.imu_dim(), c.wheel_dim(), c.dim()), (12, 8, 20));
        let names = c.column_names();
        assert_eq!(names[11], "ax.lb5");
        assert_eq!(&names[12..], WHEEL_FEATURE_NAMES.map(String::from));
        assert!(c.needs_wheel() && !FeatureConfig::default().needs_wheel());
        // Wheel alone: no IMU column kept, allowed only with wheel features.
        let alone = FeatureConfig {
            columns: Some(vec![]),
            ..c.clone()
        };
        assert!(alone.validate().is_ok());
        assert_eq!(alone.column_names(), WHEEL_FEATURE_NAMES.map(String::from));
        let none = FeatureConfig {
            wheel: None,
            ..alone.clone()
        };
        assert!(none.validate().is_err());
        let bad = FeatureConfig {
            wheel: Some(WheelFeatureParams { max_age_ms: -1.0 }),
            ..c.clone()
        };
        assert!(bad.validate().is_err());
        let s = serde_json::to_string(&c).unwrap();
        assert!(s.contains(r#""wheel":{"max_age_ms":1000.0}"#), "{s}");
        assert_eq!(serde_json::from_str::<FeatureConfig>(&s).unwrap(), c);
        let old = serde_json::to_string(&FeatureConfig::default()).unwrap();
        assert!(!old.contains("wheel"), "{old}");
    }

    #[test]
    fn streamed_wheel_features_equal_the_oracle() {
        use crate::wheel_features::tests::{oracle, reading};
        let config = FeatureConfig {
            channels: vec![Channel::Az, Channel::Gx],
            wheel: Some(WheelFeatureParams::default()),
            ..FeatureConfig::default()
        };
        let imu_only = FeatureConfig {
            wheel: None,
            ..config.clone()
        };
        let mut stream = FeatureStream::new(config).unwrap();
        let mut plain = FeatureStream::new(imu_only).unwrap();
        let wheel: Vec<WheelReading> = (0..40).map(reading).collect();
        let mut next = 0;
        let mut windows = 0;
        for i in 0..500u64 {
            let r = ImuReading {
                timestamp_ns: i * 10_000_000,
                accel: [0.0, 0.0, 9.81 + (i as f64 * 0.37).sin()],
                gyro: [(i as f64 * 0.11).cos(), 0.0, 0.0],
            };
            // Wheel readings arrive between IMU samples, as they do live.
            while next < wheel.len() && wheel[next].timestamp_ns <= r.timestamp_ns {
                stream.push_wheel(&wheel[next]).unwrap();
                next += 1;
            }
            plain.push(&r).unwrap();
            if stream.push(&r).unwrap().window_ready {
                windows += 1;
                let f = stream.framer();
                let (s, e) = (f.window_start_ns(), f.window_end_ns());
                let inside: Vec<WheelReading> = wheel
                    .iter()
                    .filter(|w| (s..=e).contains(&w.timestamp_ns))
                    .copied()
                    .collect();
                assert!(!inside.is_empty());
                assert_eq!(
                    stream.wheel_window(),
                    Some(WheelWindow::Inside(inside.len()))
                );
                let (imu, tail) = stream.features().split_at(12);
                assert_eq!(imu, plain.features(), "the IMU columns are unchanged");
                let want = oracle(&inside);
                for (j, (a, b)) in tail.iter().zip(&want).enumerate() {
                    assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{j}: {a} {b}");
                }
            }
        }
        assert_eq!(windows, 4);
        assert_eq!(plain.wheel_window(), None);
    }

    #[test]
    fn stream_matches_oracle_per_channel() {
        let config = FeatureConfig {
            channels: vec![Channel::Az, Channel::Gx],
            ..FeatureConfig::default()
        };
        let mut stream = FeatureStream::new(config).unwrap();
        let readings: Vec<ImuReading> = (0..400u64)
            .map(|i| {
                let t = i as f64 * 0.01;
                ImuReading {
                    timestamp_ns: i * 10_000_000,
                    accel: [0.0, 0.0, 9.81 + (2.0 * t).sin() + 0.3 * (31.0 * t).cos()],
                    gyro: [(7.0 * t).sin(), 0.0, 0.0],
                }
            })
            .collect();
        let mut windows = 0;
        for (i, r) in readings.iter().enumerate() {
            if stream.push(r).unwrap().window_ready {
                windows += 1;
                let first = i + 1 - 128;
                let az: Vec<f64> = readings[first..=i].iter().map(|r| r.accel[2]).collect();
                let gx: Vec<f64> = readings[first..=i].iter().map(|r| r.gyro[0]).collect();
                let mut expect = oracle::log_binning_64(&oracle::amplitude_spectrum(&az));
                expect.extend(oracle::log_binning_64(&oracle::amplitude_spectrum(&gx)));
                for (a, b) in stream.features().iter().zip(&expect) {
                    assert!((a - b).abs() <= 1e-10 * b.abs().max(1.0), "{a} vs {b}");
                }
            }
        }
        assert_eq!(windows, 3);
    }
}
