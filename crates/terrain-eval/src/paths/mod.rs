//! Evaluation paths: the dissertation's test sequences with terrain transitions
//! (§2.2; ALGORITHMS.md §1.2, A5–A8), all seeded and reproducible across platforms
//! (`rand_chacha::ChaCha8Rng::seed_from_u64`).
//!
//! **Input.** A data set's windows are numbered `0..n` in run-major time order, with
//! a class `labels[i]` and a run id `runs[i]` per window; two windows are
//! consecutive in time iff they have the same run and adjacent indices. A
//! [`WindowPool`] borrows these and the ascending indices a path may use (e.g. the
//! held-out runs, A5).
//!
//! **Output.** A [`Path`]: window indices in path order, their true labels, and the
//! [`Patch`]es it was built from. In every construction a patch is a stretch of
//! consecutive windows of one class and one run, and no window is used twice.
//!
//! **Constructions**, one file each:
//! - [`artificial_path`] (`artificial.rs`): constant-distance paths of patches of
//!   δ windows ([`ArtificialPathParams`]); blocks per A7, order per A8
//!   ([`Construction::Rounds`] by default, or [`Construction::GlobalShuffle`]);
//!   [`patch_len_for_distance`] gives δ = ⌈dist/v⌉ with A6 (dist = 0 → δ = 1).
//! - [`var_path`] (`var.rs`): "var" paths, patch length `base·2^(r mod cycle_len)`
//!   in round `r`, 2, 4, 8, 16, 32, 2, … windows by default ([`VarPathParams`]).
//! - [`natural_path`] (`natural.rs`): held-out runs joined in a random order
//!   ([`Dwell::WholeRuns`]) or cut to given dwell times ([`Dwell::Segments`]),
//!   [`NaturalPathParams`].
//! - [`MixedTimeline`] (`mixed_timeline.rs`): the labelled segments of BorealTC's
//!   mixed run `MIXED/pro_00.csv`, as realistic dwell times for
//!   [`Dwell::Segments`].
//! - [`reruns`] / [`rerun_seeds`] (`reruns.rs`): the 50 random reruns per
//!   experiment, in parallel and deterministic.
//!
//! Defaults of all parameters are listed in one table in `params.rs`
//! ([`ArtificialPathParams`] and siblings); each `validate()` returns
//! [`PathError::InvalidParameter`] naming the field.
//!
//! # Example
//!
//! ```
//! use terrain_eval::paths::{
//!     artificial_path, reruns, ArtificialPathParams, PathError, WindowPool,
//! };
//!
//! // Three single-terrain runs: run 0 and 2 are class 0, run 1 is class 1.
//! let labels = [0, 0, 0, 0, 1, 1, 1, 1, 0, 0];
//! let runs = [0, 0, 0, 0, 1, 1, 1, 1, 2, 2];
//! let held_out: Vec<usize> = (0..labels.len()).collect();
//! let pool = WindowPool::new(&labels, &runs, &held_out)?;
//!
//! let params = ArtificialPathParams { patch_len: 2, ..Default::default() };
//! let path = artificial_path(&pool, &params)?;
//! // Class 1 has 2 blocks, class 0 has 3: two rounds of one patch per class.
//! assert_eq!(path.len(), 8);
//! assert!(path.patches().iter().all(|p| p.len == 2));
//!
//! // 50 reruns with derived seeds, in parallel, results in rerun order.
//! let lengths = reruns(50, 7, |_, seed| {
//!     artificial_path(&pool, &params.clone().with_seed(seed)).map(|p| p.len())
//! });
//! assert!(lengths.iter().all(|l| matches!(l, Ok(8))));
//! # Ok::<(), PathError>(())
//! ```

mod artificial;
mod error;
mod mixed_timeline;
mod natural;
mod params;
mod path;
mod pool;
mod reruns;
mod var;

pub use artificial::{artificial_path, patch_len_for_distance};
pub use error::PathError;
pub use mixed_timeline::{BOREALTC_MIXED_TIMELINE, DEFAULT_HOP_S, LabelledSegment, MixedTimeline};
pub use natural::natural_path;
pub use params::{
    ArtificialPathParams, Construction, DEFAULT_PATCH_LEN, DEFAULT_PATH_SEED, DEFAULT_VAR_BASE,
    DEFAULT_VAR_CYCLE_LEN, Dwell, NaturalPathParams, VarPathParams,
};
pub use path::{Patch, Path};
pub use pool::WindowPool;
pub use reruns::{DEFAULT_RERUNS, GOLDEN_GAMMA, rerun_seeds, reruns, try_reruns};
pub use var::var_path;
