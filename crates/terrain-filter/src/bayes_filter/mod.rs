//! The posterior-based Bayes filter with the MSPRT hold (dissertation Ch. 4,
//! Algorithm 1 and Fig. 4.2, corrected and reconstructed in ALGORITHMS.md §3;
//! errata E18–E22 and E54, ambiguities A24–A26).
//!
//! A classifier gives the class posterior `P_t(i) = p(c_t = i | x_t)` of each
//! window. The filter smooths it over time, `p_t ∝ P_t ⊙ (M_t p_{t−1})`, with a
//! column-stochastic transition matrix `M_t` estimated from recent unfiltered
//! predictions, and an MSPRT hold changes the output class only when the new
//! class's filtered probability exceeds a threshold T. Class `i` is entry `i` of
//! every posterior (an index into the model's class names); 2 ≤ k ≤ 16. One
//! window is one step (one second of travel at the default hop of 100 samples
//! at 100 Hz).
//!
//! - [`PosteriorBayesFilter`] (`filter.rs`): the streaming filter; one
//!   [`FilterStep`] per window, no allocation after construction, [`reset`](PosteriorBayesFilter::reset)
//!   for gaps. It takes a [`Posterior`] (`posterior.rs`), a posterior checked
//!   once where it is made; [`Posteriors`] checks a whole matrix once. Parameters: [`BayesFilterParams`] (`params.rs`), with the A24
//!   and A25 options [`WindowReading`] and [`MsprtScope`].
//! - [`TransitionScheme`] (`transition.rs`): static (1/k), constant window w,
//!   adaptive window; [`predict`] computes `M·p` in O(k).
//! - [`TransitionScheme::ExpectedDwell`] (`dwell.rs`, beyond the
//!   dissertation): an HMM forward filter with a fixed stay probability
//!   `1 − 1/D` from an expected dwell of D windows; [`predict_dwell`].
//! - [`Msprt`] (`msprt.rs`): the hold of Fig. 4.2 and its [`MsprtDecision`]s.
//! - [`threshold_split`] (`split.rs`): the 2/3 : 1/3 split by runs of §4.4.2.
//! - [`select_filter`] (`selection.rs`): the joint choice of scheme, window and
//!   threshold of §3.4 from held-out posteriors, giving a serialisable
//!   [`FilterChoice`] for the model file; on artificial or natural paths, by
//!   the TPR or by [`SelectionCriterion::TprAndCoherence`] (`criterion.rs`,
//!   issue #13: TPR less a penalty on extra segments, no filter below its
//!   single observation, the static scheme only when it measurably wins).
//!
//! Probabilities go through [`terrain_dsp::log_space`] (`normalize`, and
//! `argmax` with ties to the lowest index, A2).
//!
//! # Example
//!
//! ```
//! use terrain_filter::bayes_filter::{
//!     BayesFilterParams, DEFAULT_SUM_TOLERANCE, MsprtDecision, Posterior, PosteriorBayesFilter,
//!     TransitionScheme,
//! };
//!
//! let params = BayesFilterParams::new(3)
//!     .with_scheme(TransitionScheme::AdaptiveWindow)
//!     .with_threshold(0.9);
//! let mut filter = PosteriorBayesFilter::new(params)?;
//! // Checked once, where the classifier wrote it.
//! let road = Posterior::new(&[0.8, 0.1, 0.1], 3, DEFAULT_SUM_TOLERANCE)?;
//! let grass = Posterior::new(&[0.05, 0.9, 0.05], 3, DEFAULT_SUM_TOLERANCE)?;
//! for _ in 0..4 {
//!     filter.step(road)?;
//! }
//! // An isolated, confident misclassification is held...
//! let step = filter.step(grass)?;
//! assert_eq!((step.single_class, step.filtered_class), (1, 0));
//! assert_eq!(step.decision, MsprtDecision::HoldRejected);
//! // ...and a real change comes through one window later.
//! let step = filter.step(grass)?;
//! assert_eq!(step.filtered_class, 1);
//! assert!(step.msprt_switched);
//! assert!((step.filtered().iter().sum::<f64>() - 1.0).abs() < 1e-12);
//! # Ok::<(), terrain_filter::bayes_filter::FilterError>(())
//! ```

mod criterion;
mod dwell;
mod error;
mod filter;
mod msprt;
mod params;
mod posterior;
mod selection;
mod split;
mod transition;
mod window;

pub use criterion::{
    CoherenceWeights, DEFAULT_SEGMENT_WEIGHT, DEFAULT_STATIC_MARGIN, DEFAULT_STATIC_Z,
    SelectionCriterion, StaticVerdict,
};
pub use dwell::{dwell_stay_probability, predict_dwell};
pub use error::FilterError;
pub use filter::{FilterStep, PosteriorBayesFilter};
pub use msprt::{Msprt, MsprtDecision, WindowAction};
pub use params::{
    BayesFilterParams, DEFAULT_MAX_WINDOW, DEFAULT_SUM_TOLERANCE, DEFAULT_THRESHOLD, MAX_CLASSES,
    MAX_WINDOW_LIMIT, MsprtScope, WindowReading,
};
pub use posterior::{Posterior, Posteriors, check_posterior};
pub use selection::{
    CandidateScore, ChoiceCoherence, ClassScore, DEFAULT_NATURAL_RERUNS, DEFAULT_PATCH_LENS,
    DEFAULT_PATHS_PER_PATCH_LEN, DEFAULT_SELECTION_SEED, EstimationPaths, FilterChoice,
    SelectionParams, ThresholdTie, select_filter, threshold_grid,
};
pub use split::{
    DEFAULT_ESTIMATION_FRACTION, DEFAULT_GUARD_WINDOWS, DEFAULT_SPLIT_SEED, ThresholdSplit,
    ThresholdSplitParams, threshold_split,
};
pub use transition::{TransitionScheme, predict, stay_probability, write_transition_matrix};
