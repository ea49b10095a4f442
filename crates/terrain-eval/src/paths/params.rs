//! Parameters of the three path constructions, with their defaults in one place.
//!
//! | struct | field | default | rule checked by `validate()` |
//! |---|---|---|---|
//! | [`ArtificialPathParams`] | `patch_len` (δ, windows) | [`DEFAULT_PATCH_LEN`] = 10 | ≥ 1 |
//! | | `construction` | [`Construction::Rounds`] (A8) | – |
//! | | `seed` | [`DEFAULT_PATH_SEED`] = 0 | – |
//! | [`VarPathParams`] | `base` (windows) | [`DEFAULT_VAR_BASE`] = 2 | ≥ 1 |
//! | | `cycle_len` (rounds) | [`DEFAULT_VAR_CYCLE_LEN`] = 5 | ≥ 1, and `base·2^(cycle_len−1)` fits in `usize` |
//! | | `seed` | [`DEFAULT_PATH_SEED`] = 0 | – |
//! | [`NaturalPathParams`] | `dwell` | [`Dwell::WholeRuns`] | `Segments`: non-empty, every length ≥ 1 |
//! | | `seed` | [`DEFAULT_PATH_SEED`] = 0 | – |
//!
//! δ = 10 is the thesis's shortest patch at its slowest speed (dist = 2 m at
//! 0.2 m/s, ALGORITHMS.md §1.2); use
//! [`patch_len_for_distance`](super::patch_len_for_distance) to derive δ from a
//! distance and a speed. The var defaults give patch lengths 2, 4, 8, 16, 32, 2, …
//! windows. Every parameter struct is plain serde data (`deny_unknown_fields`,
//! missing fields take the defaults), so it can sit in a config file.

use serde::{Deserialize, Serialize};

use super::PathError;

/// Default seed of every path construction.
pub const DEFAULT_PATH_SEED: u64 = 0;
/// Default artificial patch length δ, in windows.
pub const DEFAULT_PATCH_LEN: usize = 10;
/// Default var base patch length, in windows.
pub const DEFAULT_VAR_BASE: usize = 2;
/// Default var cycle length, in rounds.
pub const DEFAULT_VAR_CYCLE_LEN: usize = 5;

/// How the patches of a constant-distance path are ordered (ALGORITHMS.md A8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Construction {
    /// Rounds: each round draws one patch per class, in a fresh random class order;
    /// stop when any class runs out (so every class gets the same number of
    /// patches, and no two patches of one round share a class). The default; the
    /// same construction as the var scheme.
    #[default]
    Rounds,
    /// One global shuffle of all patches of all classes. Uses every complete block,
    /// so classes keep their pool proportions, and same-class neighbours occur.
    GlobalShuffle,
}

/// Parameters of [`artificial_path`](super::artificial_path), the constant-distance
/// path (ALGORITHMS.md §1.2, A7, A8).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArtificialPathParams {
    /// Patch length δ in windows (one window = one hop of travel); ≥ 1.
    pub patch_len: usize,
    /// How patches are ordered (A8).
    pub construction: Construction,
    /// Seed of the block shuffles and the class orders.
    pub seed: u64,
}

impl Default for ArtificialPathParams {
    fn default() -> Self {
        Self {
            patch_len: DEFAULT_PATCH_LEN,
            construction: Construction::default(),
            seed: DEFAULT_PATH_SEED,
        }
    }
}

impl ArtificialPathParams {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`PathError::InvalidParameter`] naming `patch_len` if it is 0.
    pub fn validate(&self) -> Result<(), PathError> {
        if self.patch_len == 0 {
            return Err(PathError::invalid(
                "patch_len",
                self.patch_len,
                "a patch needs at least 1 window (A6: dist = 0 means δ = 1)",
            ));
        }
        Ok(())
    }

    /// The same parameters with another seed (for reruns).
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

/// Parameters of [`var_path`](super::var_path): in round `r` every patch has
/// `base·2^(r mod cycle_len)` windows (ALGORITHMS.md §1.2 "var" paths).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VarPathParams {
    /// Patch length of round 0 (and of every `cycle_len`-th round), in windows; ≥ 1.
    pub base: usize,
    /// Number of doublings before the length resets to `base`; ≥ 1.
    pub cycle_len: usize,
    /// Seed of the class orders and interval choices.
    pub seed: u64,
}

impl Default for VarPathParams {
    fn default() -> Self {
        Self {
            base: DEFAULT_VAR_BASE,
            cycle_len: DEFAULT_VAR_CYCLE_LEN,
            seed: DEFAULT_PATH_SEED,
        }
    }
}

impl VarPathParams {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`PathError::InvalidParameter`] naming `base` if it is 0, or `cycle_len` if
    /// it is 0 or so large that `base·2^(cycle_len−1)` overflows `usize`.
    pub fn validate(&self) -> Result<(), PathError> {
        self.patch_lens().map(|_| ())
    }

    /// The patch lengths of one cycle, `[base, 2·base, …, base·2^(cycle_len−1)]`
    /// (`[2, 4, 8, 16, 32]` by default); round `r` uses entry `r mod cycle_len`.
    ///
    /// # Errors
    ///
    /// As [`VarPathParams::validate`].
    pub fn patch_lens(&self) -> Result<Vec<usize>, PathError> {
        if self.base == 0 {
            return Err(PathError::invalid(
                "base",
                self.base,
                "a patch needs at least 1 window",
            ));
        }
        if self.cycle_len == 0 {
            return Err(PathError::invalid(
                "cycle_len",
                self.cycle_len,
                "a cycle needs at least 1 round",
            ));
        }
        let mut lens = Vec::with_capacity(self.cycle_len.min(usize::BITS as usize));
        let mut len = self.base;
        for round in 0..self.cycle_len {
            if round > 0 {
                len = len.checked_mul(2).ok_or_else(|| {
                    PathError::invalid(
                        "cycle_len",
                        self.cycle_len,
                        "base·2^(cycle_len−1) overflows usize",
                    )
                })?;
            }
            lens.push(len);
        }
        Ok(lens)
    }

    /// The same parameters with another seed (for reruns).
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

/// How a natural path spends its time on each terrain.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Dwell {
    /// The pool's runs, each whole, joined end to end in a seeded random order. The
    /// default: uses every pool window exactly once.
    #[default]
    WholeRuns,
    /// Segments of these lengths in windows, used cyclically (segment `s` has
    /// `lengths[s mod len]`), alternating classes; see
    /// [`natural_path`](super::natural_path) for the exact rule. Realistic lengths
    /// come from [`MixedTimeline::dwell`](super::MixedTimeline::dwell).
    Segments(Vec<usize>),
}

/// Parameters of [`natural_path`](super::natural_path) (ALGORITHMS.md §1.2 natural
/// paths, built from held-out single-terrain runs).
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NaturalPathParams {
    /// Whole runs, or segments of given lengths.
    pub dwell: Dwell,
    /// Seed of the run order, or of the segment classes.
    pub seed: u64,
}

impl NaturalPathParams {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`PathError::InvalidParameter`] naming `dwell` if it is `Segments` with no
    /// length or with a length of 0.
    pub fn validate(&self) -> Result<(), PathError> {
        if let Dwell::Segments(lengths) = &self.dwell {
            if lengths.is_empty() {
                return Err(PathError::invalid(
                    "dwell",
                    "Segments([])",
                    "needs at least one segment length",
                ));
            }
            if let Some(position) = lengths.iter().position(|&l| l == 0) {
                return Err(PathError::invalid(
                    "dwell",
                    format!("Segments(..), entry {position} = 0"),
                    "every segment length must be at least 1 window",
                ));
            }
        }
        Ok(())
    }

    /// The same parameters with another seed (for reruns).
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(err: PathError) -> &'static str {
        match err {
            PathError::InvalidParameter { field, .. } => field,
            other => panic!("expected InvalidParameter, got {other:?}"),
        }
    }

    #[test]
    fn defaults_are_valid_and_documented_values() {
        let a = ArtificialPathParams::default();
        assert_eq!(
            (a.patch_len, a.construction, a.seed),
            (10, Construction::Rounds, 0)
        );
        a.validate().unwrap();
        let v = VarPathParams::default();
        assert_eq!((v.base, v.cycle_len, v.seed), (2, 5, 0));
        assert_eq!(v.patch_lens().unwrap(), vec![2, 4, 8, 16, 32]);
        let n = NaturalPathParams::default();
        assert_eq!((&n.dwell, n.seed), (&Dwell::WholeRuns, 0));
        n.validate().unwrap();
    }

    #[test]
    fn artificial_patch_len_zero_is_rejected() {
        let p = ArtificialPathParams {
            patch_len: 0,
            ..Default::default()
        };
        let err = p.validate().unwrap_err();
        assert!(err.to_string().contains("patch_len` = 0"), "{err}");
        assert_eq!(field_of(err), "patch_len");
        ArtificialPathParams {
            patch_len: 1,
            ..Default::default()
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn var_base_zero_is_rejected() {
        let p = VarPathParams {
            base: 0,
            ..Default::default()
        };
        assert_eq!(field_of(p.validate().unwrap_err()), "base");
    }

    #[test]
    fn var_cycle_len_zero_is_rejected() {
        let p = VarPathParams {
            cycle_len: 0,
            ..Default::default()
        };
        assert_eq!(field_of(p.validate().unwrap_err()), "cycle_len");
    }

    #[test]
    fn var_cycle_len_overflow_is_rejected() {
        let bits = usize::BITS as usize;
        // base 1: lengths up to 2^(bits−1) fit, one more doubling does not.
        let fits = VarPathParams {
            base: 1,
            cycle_len: bits,
            ..Default::default()
        };
        assert_eq!(
            fits.patch_lens().unwrap().last(),
            Some(&(1usize << (bits - 1)))
        );
        let overflows = VarPathParams {
            base: 1,
            cycle_len: bits + 1,
            ..Default::default()
        };
        assert_eq!(field_of(overflows.validate().unwrap_err()), "cycle_len");
        let huge = VarPathParams {
            base: 3,
            cycle_len: usize::MAX,
            ..Default::default()
        };
        assert_eq!(field_of(huge.validate().unwrap_err()), "cycle_len");
    }

    #[test]
    fn var_patch_lens_follow_base_and_cycle() {
        let p = VarPathParams {
            base: 3,
            cycle_len: 3,
            seed: 1,
        };
        assert_eq!(p.patch_lens().unwrap(), vec![3, 6, 12]);
        let one = VarPathParams {
            base: 5,
            cycle_len: 1,
            seed: 1,
        };
        assert_eq!(one.patch_lens().unwrap(), vec![5]);
    }

    #[test]
    fn natural_empty_segments_are_rejected() {
        let p = NaturalPathParams {
            dwell: Dwell::Segments(vec![]),
            seed: 0,
        };
        assert_eq!(field_of(p.validate().unwrap_err()), "dwell");
    }

    #[test]
    fn natural_zero_segment_is_rejected() {
        let p = NaturalPathParams {
            dwell: Dwell::Segments(vec![3, 0, 2]),
            seed: 0,
        };
        let err = p.validate().unwrap_err();
        assert!(err.to_string().contains("entry 1 = 0"), "{err}");
        assert_eq!(field_of(err), "dwell");
        NaturalPathParams {
            dwell: Dwell::Segments(vec![1]),
            seed: 0,
        }
        .validate()
        .unwrap();
    }

    #[test]
    fn with_seed_changes_only_the_seed() {
        let a = ArtificialPathParams::default().with_seed(9);
        assert_eq!(
            a,
            ArtificialPathParams {
                seed: 9,
                ..Default::default()
            }
        );
        assert_eq!(VarPathParams::default().with_seed(9).seed, 9);
        assert_eq!(NaturalPathParams::default().with_seed(9).seed, 9);
    }

    #[test]
    fn params_are_plain_serde_data() {
        let p: ArtificialPathParams =
            serde_json::from_str(r#"{"patch_len": 4, "construction": "GlobalShuffle"}"#).unwrap();
        assert_eq!(
            p,
            ArtificialPathParams {
                patch_len: 4,
                construction: Construction::GlobalShuffle,
                seed: DEFAULT_PATH_SEED
            }
        );
        let v: VarPathParams = serde_json::from_str("{}").unwrap();
        assert_eq!(v, VarPathParams::default());
        let n: NaturalPathParams =
            serde_json::from_str(r#"{"dwell": {"Segments": [3, 5]}, "seed": 7}"#).unwrap();
        assert_eq!(n.dwell, Dwell::Segments(vec![3, 5]));
        let back: NaturalPathParams =
            serde_json::from_str(&serde_json::to_string(&n).unwrap()).unwrap();
        assert_eq!(back, n);
        assert!(serde_json::from_str::<VarPathParams>(r#"{"bsae": 2}"#).is_err());
    }
}
