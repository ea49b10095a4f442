//! The DAS spectra and raw windows of a data set, owned, for the
//! representations of feature selection and consensus k estimation
//! ([`SpectralData`] borrows them).
//!
//! Every recording is framed on its own with the same
//! [`FeatureStream`](terrain_dsp::FeatureStream) (DAS of the configured
//! channels) that `terrain_eval::dataset::extract_windows` runs, and the rows
//! are laid out run-major in recording order. So row i here is row i of
//! `extract_windows(data, config)` for any descriptor with the same framing
//! (window, hop, sample rate, gap tolerance, channels): the consensus
//! representations and the LB features of the final clustering describe the
//! same windows (a test checks it against `extract_windows` bit for bit).

use rayon::prelude::*;
use terrain_dsp::{Channel, FeatureConfig, FeatureKind, FeatureStream};
use terrain_eval::dataset::{Dataset, Recording};

use super::error::SelectionError;
use super::transforms::SpectralData;

/// DAS spectra and raw windows of every window of a data set.
#[derive(Debug, Clone, PartialEq)]
pub struct SpectralWindows {
    /// DAS amplitudes, row-major `n × (channels · das_bins)`, channel-major.
    pub das: Vec<f64>,
    /// DAS bins per channel, window / 2.
    pub das_bins: usize,
    /// Raw windows, row-major `n × (channels · window)`, channel-major.
    pub windows: Vec<f64>,
    /// Samples per window.
    pub window: usize,
    /// Windows of each recording, in recording order (zeros included).
    pub per_recording: Vec<usize>,
    /// Lengths of the time-ordered sequences: `per_recording` without the
    /// recordings that gave no window.
    pub sequences: Vec<usize>,
}

impl SpectralWindows {
    /// Frames every recording of `data` with the framing of `config` (its
    /// descriptor and kept columns are ignored: the DAS of all its channels is
    /// computed).
    ///
    /// Errors: an invalid configuration, a gyroscope channel for a recording
    /// without angular rates ([`SelectionError::MissingChannel`]), or a
    /// `terrain-dsp` failure.
    pub fn extract(data: &Dataset, config: &FeatureConfig) -> Result<Self, SelectionError> {
        let das_config = FeatureConfig {
            features: FeatureKind::Das,
            columns: None,
            ..config.clone()
        };
        das_config.validate()?;
        let per_run: Vec<(Vec<f64>, Vec<f64>)> = data
            .recordings
            .par_iter()
            .map(|r| frame(r, &das_config))
            .collect::<Result<_, _>>()?;
        let window = das_config.window;
        let channels = das_config.channels.len();
        let per_recording: Vec<usize> = per_run
            .iter()
            .map(|(_, w)| w.len() / (window * channels))
            .collect();
        let mut das = Vec::with_capacity(per_run.iter().map(|r| r.0.len()).sum());
        let mut windows = Vec::with_capacity(per_run.iter().map(|r| r.1.len()).sum());
        for (d, w) in per_run {
            das.extend(d);
            windows.extend(w);
        }
        Ok(Self {
            das,
            das_bins: window / 2,
            windows,
            window,
            sequences: per_recording.iter().copied().filter(|&n| n > 0).collect(),
            per_recording,
        })
    }

    /// Number of windows.
    pub fn len(&self) -> usize {
        self.per_recording.iter().sum()
    }

    /// Whether there are no windows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The borrowed view the transforms and [`Consensus`](crate::k_estimation::Consensus) take.
    pub fn data(&self) -> SpectralData<'_> {
        SpectralData::new(&self.das, self.das_bins, &self.sequences).with_windows(&self.windows)
    }
}

/// (DAS, raw windows) of one recording.
fn frame(rec: &Recording, config: &FeatureConfig) -> Result<(Vec<f64>, Vec<f64>), SelectionError> {
    if !rec.has_gyro
        && let Some(c) = config
            .channels
            .iter()
            .find(|c| matches!(c, Channel::Gx | Channel::Gy | Channel::Gz))
    {
        return Err(SelectionError::MissingChannel {
            path: rec.path.clone(),
            channel: c.name(),
        });
    }
    let mut stream = FeatureStream::new(config.clone())?;
    let channels = config.channels.len();
    let expect = rec.samples.len() / config.hop.max(1) + 1;
    let mut das = Vec::with_capacity(expect * config.dim());
    let mut windows = Vec::with_capacity(expect * channels * config.window);
    for s in &rec.samples {
        if stream.push(s)?.window_ready {
            das.extend_from_slice(stream.features());
            for c in 0..channels {
                windows.extend_from_slice(stream.framer().window(c));
            }
        }
    }
    Ok((das, windows))
}
