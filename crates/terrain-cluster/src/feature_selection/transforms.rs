//! The feature transforms compared with selection (ALGORITHMS.md §8.6,
//! dissertation §8.3.3) and the three MI-based ones of §9.5 (§9.3.1):
//!
//! | [`Transform`] | output (per default, one channel) | from |
//! |---|---|---|
//! | `Le` | the first m = 6 DAS bins a_0..a_5 (§1.6) | `terrain_dsp::LowEnergy` |
//! | `Ld` | [sign changes, r_1, ‖s‖, min, max, std] (§1.5) | `terrain_dsp::LowDimensionalDescriptor` on the raw windows |
//! | `Lb` | the 6 log-bin means of a_0..a_31 (§1.4) | `terrain_dsp::LogBinning` |
//! | `Pca` | the top m = 6 PCs of the z-scored DAS (§1.8, A11 signs) | `terrain_dsp::ZScore`, `terrain_dsp::Pca` |
//! | `PcaMi` | cluster PCA6 (§8.1 pipeline), keep the m = 6 DAS bins of largest KSG MI with those labels | |
//! | `MiBinning` | cluster the DAS, sort the bins by MI (descending), take the top 32 (A53) and average them in bins of 1, 1, 2, 4, 8, 16 in MI order | |
//! | `PcaMiBinning` | as `MiBinning`, with the labels of the PCA6 clustering | |
//!
//! For a multi-channel stack (columns channel-major, as
//! `terrain_dsp::FeatureConfig` lays them out) LE, LB and LD are applied per
//! channel; PCA and the MI rankings run over all columns of the stack. Ties in
//! an MI ranking keep the lower column index first. The outputs are raw
//! (not z-scored): the pipeline z-scores what it clusters.

use terrain_dsp::{LD_LEN, LogBinning, LowDimensionalDescriptor, LowEnergy, Pca, ZScore};
use terrain_math::CheckError;

use super::error::{SelectionError, check_len, check_matrix, invalid};
use super::ksg::KsgParams;
use super::mi_backward::{DEFAULT_TARGET, largest, mi_ranking};
use super::pipeline::{ClusteringPipeline, PipelineParams};

/// The MI-binning span of A53: the top 32 bins, mirroring LB's a_0..a_31.
pub const DEFAULT_MI_BINNING_SPAN: usize = 32;

/// The spectra (and optionally the raw windows) of n windows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralData<'a> {
    /// DAS amplitudes |G_n| (no window, no 1/M), row-major
    /// `n × (channels · das_bins)`, channel-major columns.
    pub das: &'a [f64],
    /// DAS bins per channel, M/2 (64 at M = 128).
    pub das_bins: usize,
    /// The raw windows, row-major `n × (channels · window)`, channel-major;
    /// needed by LD only.
    pub windows: Option<&'a [f64]>,
    /// Samples per window, M (128).
    pub window: usize,
    /// Lengths of the time-ordered sequences (summing to n).
    pub sequences: &'a [usize],
}

impl<'a> SpectralData<'a> {
    /// DAS of `das_bins` bins per channel, windows of `2·das_bins` samples, no
    /// raw windows.
    pub fn new(das: &'a [f64], das_bins: usize, sequences: &'a [usize]) -> Self {
        Self {
            das,
            das_bins,
            windows: None,
            window: 2 * das_bins,
            sequences,
        }
    }

    /// The same data with raw windows (`n × channels·window`) for LD.
    pub fn with_windows(mut self, windows: &'a [f64]) -> Self {
        self.windows = Some(windows);
        self
    }

    /// Checks the shapes and returns (n, channels).
    pub fn check(&self) -> Result<(usize, usize), SelectionError> {
        if self.das_bins == 0 {
            return Err(invalid("das_bins", 0, "must be at least 1"));
        }
        let width = check_matrix("DAS matrix", self.das, 1)?;
        let rows = self.sequences.iter().sum::<usize>();
        if rows == 0 || !width.is_multiple_of(rows) {
            return Err(SelectionError::Check(CheckError::Length {
                what: "DAS matrix (values; rows = sum of sequence lengths)",
                got: width,
                expected: rows.max(1) * self.das_bins,
            }));
        }
        let cols = width / rows;
        if !cols.is_multiple_of(self.das_bins) {
            return Err(SelectionError::Check(CheckError::Length {
                what: "DAS columns (a multiple of das_bins)",
                got: cols,
                expected: (cols / self.das_bins).max(1) * self.das_bins,
            }));
        }
        if let Some(w) = self.windows {
            check_matrix("raw windows", w, 1)?;
            check_len(
                "raw windows",
                w.len(),
                rows * (cols / self.das_bins) * self.window,
            )?;
        }
        Ok((rows, cols / self.das_bins))
    }

    /// Number of DAS columns, channels · das_bins.
    fn das_cols(&self, channels: usize) -> usize {
        channels * self.das_bins
    }
}

/// The transforms of §8.6 and §9.5.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Transform {
    /// Low energy: the first m DAS bins per channel.
    Le,
    /// The low-dimensional descriptor of the raw windows.
    Ld,
    /// The MFCC-like log binning.
    Lb,
    /// The top m principal components of the z-scored DAS.
    Pca,
    /// MI-binning: log bins of the DAS bins in MI order (labels from the DAS).
    MiBinning,
    /// PCA-MI: the top m DAS bins by MI with the PCA-m clustering.
    PcaMi,
    /// PCA-MI-binning: MI-binning with the labels of the PCA-m clustering.
    PcaMiBinning,
}

impl Transform {
    /// The short name used in reports ("le", "ld", "lb", "pca", "mi-binning",
    /// "pca-mi", "pca-mi-binning").
    pub fn name(self) -> &'static str {
        match self {
            Transform::Le => "le",
            Transform::Ld => "ld",
            Transform::Lb => "lb",
            Transform::Pca => "pca",
            Transform::MiBinning => "mi-binning",
            Transform::PcaMi => "pca-mi",
            Transform::PcaMiBinning => "pca-mi-binning",
        }
    }
}

/// Parameters of [`apply`]. Defaults: m = 6, span 32 (A53), the default
/// pipeline, KSG k = 3.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransformParams {
    /// Output dimension m of LE (per channel), PCA and PCA-MI, and the number
    /// of PCs clustered by PCA-MI and PCA-MI-binning; ≥ 1.
    pub m: usize,
    /// How many top-MI bins MI-binning averages: a power of two (32 gives bins
    /// of 1, 1, 2, 4, 8, 16, i.e. 6 outputs).
    pub span: usize,
    /// The pipeline that labels the DAS or PCA features of the MI transforms
    /// (its `k` is the number of clusters).
    pub pipeline: PipelineParams,
    /// The MI estimator.
    pub ksg: KsgParams,
}

impl TransformParams {
    /// k clusters for the MI transforms, every other field at its default.
    pub fn new(k: usize) -> Self {
        Self {
            m: DEFAULT_TARGET,
            span: DEFAULT_MI_BINNING_SPAN,
            pipeline: PipelineParams::new(k),
            ksg: KsgParams::default(),
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SelectionError> {
        if self.m == 0 {
            return Err(invalid("m", 0, "must be at least 1"));
        }
        if self.span == 0 || !self.span.is_power_of_two() {
            return Err(invalid("span", self.span, "must be a power of two"));
        }
        self.pipeline.validate()?;
        self.ksg.validate()
    }
}

/// A transformed feature matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Transformed {
    /// Which transform.
    pub transform: Transform,
    /// The features, row-major `n × d`, not z-scored.
    pub x: Vec<f64>,
    /// Their dimension d.
    pub d: usize,
    /// For the transforms that average DAS columns (LE, LB, PCA-MI and the
    /// MI-binnings): `bins[j]` are the DAS columns whose mean is output
    /// column j (one column each for LE and PCA-MI). Empty for PCA and LD.
    pub bins: Vec<Vec<usize>>,
    /// KSG MI (nats) of every DAS column with the labels, for the MI
    /// transforms; empty otherwise.
    pub mi: Vec<f64>,
}

/// Applies `transform` to `data`.
pub fn apply(
    transform: Transform,
    data: &SpectralData<'_>,
    params: &TransformParams,
) -> Result<Transformed, SelectionError> {
    params.validate()?;
    let (_, channels) = data.check()?;
    match transform {
        Transform::Le => low_energy(data, params.m),
        Transform::Lb => log_binning(data),
        Transform::Ld => low_dimensional(data),
        Transform::Pca => pca(data, params.m),
        Transform::PcaMi | Transform::PcaMiBinning => {
            let p = pca(data, params.m)?;
            let labels =
                ClusteringPipeline::run(&p.x, p.d, data.sequences, &params.pipeline)?.labels;
            if transform == Transform::PcaMi {
                mi_top_columns(data, &labels, params.m, &params.ksg)
            } else {
                mi_binning(
                    data,
                    &labels,
                    params.span,
                    &params.ksg,
                    Transform::PcaMiBinning,
                )
            }
        }
        Transform::MiBinning => {
            let cols = data.das_cols(channels);
            let labels =
                ClusteringPipeline::run(data.das, cols, data.sequences, &params.pipeline)?.labels;
            mi_binning(
                data,
                &labels,
                params.span,
                &params.ksg,
                Transform::MiBinning,
            )
        }
    }
}

/// LE m: the first m DAS bins of every channel.
pub fn low_energy(data: &SpectralData<'_>, m: usize) -> Result<Transformed, SelectionError> {
    let (_, channels) = data.check()?;
    let le = LowEnergy::new(m, data.das_bins)?;
    let mut x = Vec::with_capacity(data.das.len() / data.das_bins * m);
    let mut out = vec![0.0; m];
    for spectrum in data.das.chunks_exact(data.das_bins) {
        le.compute(spectrum, &mut out)?;
        x.extend_from_slice(&out);
    }
    let bins = (0..channels)
        .flat_map(|c| (0..m).map(move |j| vec![c * data.das_bins + j]))
        .collect();
    Ok(Transformed {
        transform: Transform::Le,
        x,
        d: m * channels,
        bins,
        mi: Vec::new(),
    })
}

/// LB: the log-bin means of every channel (6 per channel for 64 bins).
pub fn log_binning(data: &SpectralData<'_>) -> Result<Transformed, SelectionError> {
    let (_, channels) = data.check()?;
    let lb = LogBinning::new(data.das_bins)?;
    let b = lb.bins();
    let mut x = Vec::with_capacity(data.das.len() / data.das_bins * b);
    let mut out = vec![0.0; b];
    for spectrum in data.das.chunks_exact(data.das_bins) {
        lb.compute(spectrum, &mut out)?;
        x.extend_from_slice(&out);
    }
    let bins = (0..channels)
        .flat_map(|c| {
            let lb = &lb;
            (0..b).map(move |i| lb.bin_range(i).map(|j| c * data.das_bins + j).collect())
        })
        .collect();
    Ok(Transformed {
        transform: Transform::Lb,
        x,
        d: b * channels,
        bins,
        mi: Vec::new(),
    })
}

/// LD of every channel's raw window.
pub fn low_dimensional(data: &SpectralData<'_>) -> Result<Transformed, SelectionError> {
    let (_, channels) = data.check()?;
    let windows = data.windows.ok_or(SelectionError::MissingInput {
        transform: "LD",
        what: "the raw windows",
    })?;
    let ld = LowDimensionalDescriptor;
    let mut x = Vec::with_capacity(windows.len() / data.window * LD_LEN);
    let mut out = [0.0; LD_LEN];
    for w in windows.chunks_exact(data.window) {
        ld.compute(w, &mut out)?;
        x.extend_from_slice(&out);
    }
    Ok(Transformed {
        transform: Transform::Ld,
        x,
        d: LD_LEN * channels,
        bins: Vec::new(),
        mi: Vec::new(),
    })
}

/// PCA m: the top m PCs of the z-scored DAS stack.
pub fn pca(data: &SpectralData<'_>, m: usize) -> Result<Transformed, SelectionError> {
    let (_, channels) = data.check()?;
    let cols = data.das_cols(channels);
    let mut z = data.das.to_vec();
    ZScore::fit(data.das, cols)?.transform(&mut z)?;
    let p = Pca::fit(&z, cols, m)?;
    Ok(Transformed {
        transform: Transform::Pca,
        x: p.transform(&z)?,
        d: m,
        bins: Vec::new(),
        mi: Vec::new(),
    })
}

/// PCA-MI from given labels: the m DAS columns of largest MI with `labels`.
pub fn mi_top_columns(
    data: &SpectralData<'_>,
    labels: &[u32],
    m: usize,
    ksg: &KsgParams,
) -> Result<Transformed, SelectionError> {
    mi_top_columns_with(data, m, |das, cols| mi_ranking(das, cols, labels, ksg))
}

/// [`mi_top_columns`] with the MI ranking of the DAS columns supplied by
/// `mi(das, cols)` (the consensus computes it once per labelling).
pub(crate) fn mi_top_columns_with(
    data: &SpectralData<'_>,
    m: usize,
    mi: impl FnOnce(&[f64], usize) -> Result<Vec<f64>, SelectionError>,
) -> Result<Transformed, SelectionError> {
    let (_, channels) = data.check()?;
    let cols = data.das_cols(channels);
    if m == 0 || m > cols {
        return Err(invalid(
            "m",
            m,
            "must be between 1 and the number of DAS columns",
        ));
    }
    let mi = mi(data.das, cols)?;
    let top = largest(&mi, m);
    Ok(Transformed {
        transform: Transform::PcaMi,
        x: super::error::gather_columns(data.das, cols, &top),
        d: m,
        bins: top.iter().map(|&c| vec![c]).collect(),
        mi,
    })
}

/// MI-binning from given labels: the top `span` DAS columns by MI, averaged in
/// log bins (1, 1, 2, 4, … in MI order). `transform` labels the result
/// (`MiBinning` or `PcaMiBinning`).
pub fn mi_binning(
    data: &SpectralData<'_>,
    labels: &[u32],
    span: usize,
    ksg: &KsgParams,
    transform: Transform,
) -> Result<Transformed, SelectionError> {
    mi_binning_with(data, span, transform, |das, cols| {
        mi_ranking(das, cols, labels, ksg)
    })
}

/// [`mi_binning`] with the MI ranking of the DAS columns supplied by
/// `mi(das, cols)`.
pub(crate) fn mi_binning_with(
    data: &SpectralData<'_>,
    span: usize,
    transform: Transform,
    mi: impl FnOnce(&[f64], usize) -> Result<Vec<f64>, SelectionError>,
) -> Result<Transformed, SelectionError> {
    let (_, channels) = data.check()?;
    let cols = data.das_cols(channels);
    if span == 0 || !span.is_power_of_two() || span > cols {
        return Err(invalid(
            "span",
            span,
            "must be a power of two no larger than the number of DAS columns",
        ));
    }
    let mi = mi(data.das, cols)?;
    let top = largest(&mi, span);
    let lb = LogBinning::new(2 * span)?;
    let bins: Vec<Vec<usize>> = (0..lb.bins())
        .map(|i| lb.bin_range(i).map(|p| top[p]).collect())
        .collect();
    let x = bin_means(data.das, cols, &bins);
    Ok(Transformed {
        transform,
        d: bins.len(),
        x,
        bins,
        mi,
    })
}

/// Row by row, the mean of each bin's columns (in the bin's order) of the
/// row-major `n × cols` matrix `das`: MI-binning's output.
pub(crate) fn bin_means(das: &[f64], cols: usize, bins: &[Vec<usize>]) -> Vec<f64> {
    let mut x = Vec::with_capacity(das.len() / cols * bins.len());
    for row in das.chunks_exact(cols) {
        x.extend(
            bins.iter()
                .map(|b| b.iter().map(|&c| row[c]).sum::<f64>() / b.len() as f64),
        );
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_data::uniforms;

    /// n windows of 16 samples (8 DAS bins), two terrains in runs of 20: the
    /// second has energy at bins 4–6.
    fn data(n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut spectrum = terrain_dsp::AmplitudeSpectrum::new(16).unwrap();
        let mut u = uniforms(1);
        let mut noise = || u() - 0.5;
        let mut das = Vec::new();
        let mut windows = Vec::new();
        let mut out = [0.0; 8];
        for i in 0..n {
            let c = ((i / 20) % 2) as f64;
            let w: Vec<f64> = (0..16)
                .map(|t| {
                    let phase = |b: f64| (2.0 * std::f64::consts::PI * b * t as f64 / 16.0).cos();
                    noise() + c * (2.0 * phase(4.0) + 3.0 * phase(5.0) + 2.0 * phase(6.0))
                })
                .collect();
            spectrum.compute(&w, &mut out).unwrap();
            das.extend_from_slice(&out);
            windows.extend_from_slice(&w);
        }
        (das, windows)
    }

    #[test]
    fn params_rules() {
        assert!(TransformParams::new(2).validate().is_ok());
        let field = |p: TransformParams| match p.validate() {
            Err(SelectionError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            field(TransformParams {
                m: 0,
                ..TransformParams::new(2)
            }),
            "m"
        );
        assert_eq!(
            field(TransformParams {
                span: 12,
                ..TransformParams::new(2)
            }),
            "span"
        );
        assert_eq!(field(TransformParams::new(0)), "k");
        let mut p = TransformParams::new(2);
        p.ksg.k = 0;
        assert_eq!(field(p), "k");
    }

    #[test]
    fn spectral_transforms_use_terrain_dsp() {
        let (das, windows) = data(40);
        let seq = [40];
        let d = SpectralData::new(&das, 8, &seq).with_windows(&windows);
        let le = low_energy(&d, 3).unwrap();
        assert_eq!(le.d, 3);
        assert_eq!(&le.x[..3], &das[..3]);
        assert_eq!(le.bins, vec![vec![0], vec![1], vec![2]]);
        let lb = log_binning(&d).unwrap();
        // 8 bins: a_0..a_3 → {0}, {1}, {2, 3}.
        assert_eq!(lb.d, 3);
        assert_eq!(lb.bins, vec![vec![0], vec![1], vec![2, 3]]);
        assert!((lb.x[2] - (das[2] + das[3]) / 2.0).abs() < 1e-15);
        let ld = low_dimensional(&d).unwrap();
        assert_eq!(ld.d, 6);
        let p = pca(&d, 2).unwrap();
        assert_eq!((p.d, p.x.len()), (2, 80));
        assert!(matches!(
            low_dimensional(&SpectralData::new(&das, 8, &seq)),
            Err(SelectionError::MissingInput { .. })
        ));
        assert!(SpectralData::new(&das[..7], 8, &seq).check().is_err());
        assert!(SpectralData::new(&das, 8, &[39]).check().is_err());
    }

    #[test]
    fn mi_transforms_find_the_informative_bin() {
        let (das, _) = data(200);
        let seq = [200];
        let d = SpectralData::new(&das, 8, &seq);
        let p = TransformParams {
            m: 1,
            span: 4,
            ..TransformParams::new(2)
        };
        let signal = |b: &[usize]| b.iter().all(|c| (4..=6).contains(c));
        let t = apply(Transform::PcaMi, &d, &p).unwrap();
        assert!(signal(&t.bins[0]), "{:?} {:?}", t.bins, t.mi);
        assert_eq!(t.mi.len(), 8);
        let t = apply(Transform::MiBinning, &d, &p).unwrap();
        // span 4: bins of 1, 1, 2 in MI order; the first two are the top bins.
        assert_eq!(t.d, 3);
        assert!(
            signal(&t.bins[0]) && signal(&t.bins[1]),
            "{:?} {:?}",
            t.bins,
            t.mi
        );
        assert_eq!(
            t.bins.iter().map(Vec::len).collect::<Vec<_>>(),
            vec![1, 1, 2]
        );
        let first: Vec<f64> = das.chunks(8).map(|r| r[t.bins[0][0]]).collect();
        assert_eq!(t.x.iter().step_by(3).copied().collect::<Vec<_>>(), first);
        let t = apply(Transform::PcaMiBinning, &d, &p).unwrap();
        assert!(signal(&t.bins[0]), "{:?} {:?}", t.bins, t.mi);
        assert!(
            mi_binning(
                &d,
                &t.labels_placeholder(),
                16,
                &KsgParams::default(),
                Transform::MiBinning
            )
            .is_err()
        );
    }

    impl Transformed {
        fn labels_placeholder(&self) -> Vec<u32> {
            (0..self.x.len() / self.d).map(|i| (i % 2) as u32).collect()
        }
    }
}
