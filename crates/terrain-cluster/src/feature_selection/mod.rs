//! Unsupervised feature selection (dissertation Ch. 8; ALGORITHMS.md §8).
//!
//! Without labels, a column subset is judged by the clustering it produces:
//! [`ClusteringPipeline`] (§8.1: z-score → outlier removal → PCA-MRF init →
//! GMM-EM → MRF-EM with the estimated S̄) labels any subset
//! ([`PreparedFeatures`] holds its k-independent first steps, so that many k
//! can share them), and the algorithms use those labels:
//!
//! - [`KsgMutualInformation`]: KSG MI, continuous–continuous (algorithm 1,
//!   strict counts, E33; ψ(1) = −γ, E34) and continuous-vs-labels (Ross /
//!   scikit-learn `_compute_mi_cd`, k = 3, A42).
//! - [`MiBackward`]: the thesis's MI backward selection, r ∈
//!   [`THESIS_REMOVAL_STEPS`] with steps of min(r, |A| − target) (E35, A44).
//! - [`ForwardSelection`]: the SFS wrappers J_SSE, J_LL, J_MRF, J_cost, J_NIP,
//!   J_MI ([`Criterion`], E36, E37, A45).
//! - [`PosteriorKl`]: Figueiredo et al.'s backward posterior-KL ("post_8", E38).
//! - [`transforms`]: LE, LD, LB, PCA and the MI-based PCA-MI, MI-binning,
//!   PCA-MI-binning ([`Transform`], A53).
//!
//! [`SpectralWindows`] frames a data set's recordings into the DAS spectra
//! and raw windows these transforms (and the consensus k estimate) take, row
//! for row the windows of `terrain_eval::dataset::extract_windows`.
//!
//! A selection is expressed as [`SelectedFeatures`]: the base
//! [`FeatureConfig`](terrain_dsp::FeatureConfig), the chosen column indices
//! and names, and for spectral columns their centre frequencies (DAS bin n ↔
//! n·fs/M Hz; 0.78 Hz per bin at fs = 100 Hz, M = 128).
//!
//! Data are row-major `n × d` matrices whose row order is the time order,
//! with the lengths of their time-ordered sequences. Every randomised step is
//! seeded through [`PipelineParams::seed`].
//!
//! ```
//! use terrain_cluster::feature_selection::{MiBackward, MiBackwardParams};
//! use terrain_dsp::{FeatureConfig, FeatureKind};
//!
//! // 8 columns of which columns 2 and 5 carry two terrains in runs of 30.
//! let n = 240;
//! let x: Vec<f64> = (0..n)
//!     .flat_map(|i| {
//!         let c = ((i / 30) % 2) as f64;
//!         (0..8).map(move |j| {
//!             let noise = ((i * 8 + j) as f64 * 12.9898).sin().fract();
//!             noise + if j == 2 || j == 5 { 4.0 * c } else { 0.0 }
//!         })
//!     })
//!     .collect();
//! let params = MiBackwardParams { r: 2, target: 2, ..MiBackwardParams::new(2) };
//! let selection = MiBackward::run(&x, 8, &[n], &params)?;
//! assert_eq!(selection.selected, vec![2, 5]);
//! // As DAS columns of `az`: names and centre frequencies.
//! let base = FeatureConfig { window: 16, hop: 16, features: FeatureKind::Das, ..FeatureConfig::default() };
//! let features = selection.to_features(base)?;
//! assert_eq!(features.names, vec!["az.das2", "az.das5"]);
//! assert_eq!(features.bands_hz, vec![2.0 * 100.0 / 16.0, 5.0 * 100.0 / 16.0]);
//! # Ok::<(), terrain_cluster::feature_selection::SelectionError>(())
//! ```

mod error;
mod ksg;
mod mi_backward;
mod pipeline;
mod posterior_kl;
mod selected;
mod spectra;
pub mod transforms;
mod wrappers;

pub use error::SelectionError;
pub use ksg::{DEFAULT_KSG_NEIGHBOURS, KsgMutualInformation, KsgParams};
pub use mi_backward::{
    DEFAULT_TARGET, MiBackward, MiBackwardParams, MiBackwardStep, THESIS_REMOVAL_STEPS,
};
pub use pipeline::{ClusteringPipeline, NeighbourChoice, PipelineParams, PreparedFeatures};
pub use posterior_kl::{PosteriorKl, PosteriorKlParams, PosteriorKlStep, drop_one_divergences};
pub use selected::{SelectedFeatures, column_frequencies_hz};
pub use spectra::SpectralWindows;

pub(crate) use error::gather_columns;
pub(crate) use ksg::SortedColumns;
pub(crate) use mi_backward::Clustered;
pub use transforms::{SpectralData, Transform, TransformParams, Transformed};
pub use wrappers::{
    Criterion, ForwardParams, ForwardSelection, ForwardStep, incoherent_pairs,
    model_log_likelihood, sse, temporal_cost,
};
