//! What the selection maximises ([`SelectionCriterion`]) and how it picks the
//! winner among the scored candidates (issue #13 item 4).
//!
//! **[`SelectionCriterion::Tpr`]** (the dissertation's §3.4): the mean over
//! the paths of the average per-class TPR of the filtered classes; the
//! highest wins, ties to the threshold rule, then to the scheme listed
//! first.
//!
//! **[`SelectionCriterion::TprAndCoherence`]** (the default of training):
//! per path `p`, with the filtered TPR `TPR_p`, the filtered segments `S_p`
//! and the true segments `S*_p` (maximal stretches of one class,
//! [`terrain_eval::metrics::Coherence`]),
//!
//! ```text
//! score_p = TPR_p − w · max(0, S_p / S*_p − 1)
//! ```
//!
//! and a candidate's score is the mean over the paths. Why only segments:
//! every other coherence measure is already in the TPR window by window (a
//! detection delay of d windows is d wrong windows; a short wrong segment is
//! its wrong windows), but a one-window blip costs 1/n of the TPR while it
//! is a whole false switch for whoever reads the estimate; the segment count
//! is what the TPR cannot see. The weight w =
//! [`DEFAULT_SEGMENT_WEIGHT`] = 0.01 makes one true path's worth of extra
//! segments (S − S* = S*, e.g. 11 extra switches on a BorealTC fold's path
//! of 11 runs) cost one point of TPR: BorealTC's single observation flickers
//! at 15–20× the true segments (docs/results/filter.md), a 0.15–0.2
//! penalty, and the difference between two good filters at 2× and 4× is
//! 0.02, the size of the TPR differences between schemes, so neither term
//! swamps the other among the candidates that matter.
//!
//! Two rules then decide:
//!
//! 1. **No filter below its single observation.** A candidate whose mean
//!    filtered TPR is below the single observation's mean TPR on the same
//!    paths is not eligible (steadiness is not bought with accuracy). If no
//!    candidate is eligible, the best score among all wins and
//!    [`ChoiceCoherence::eligible`] says so.
//! 2. **The static scheme wins only when it measurably does.** Among the
//!    eligible candidates, let `a` be the best non-static and `b` the best
//!    static one. `b` is chosen only if its mean paired score difference
//!    over the paths, `mean_p(score_b,p − score_a,p)`, exceeds both
//!    [`CoherenceWeights::static_margin`] (default 0.005, half a point) and
//!    [`CoherenceWeights::static_z`] (default 2) standard errors of that
//!    mean. (The paths share windows, so the standard error is optimistic;
//!    the margin is the floor that keeps a tie a tie.) The static scheme
//!    has no temporal model at all (issue #13: it was chosen in folds where
//!    it was not better, because a 2/3 : 1/3 split of few runs could not
//!    tell).
//!
//! Ties in score go to the threshold rule ([`ThresholdTie`]), then to the
//! scheme listed first, as for [`SelectionCriterion::Tpr`].

use serde::{Deserialize, Serialize};

use super::{FilterError, TransitionScheme};

/// A26: which threshold wins a tie in score.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum ThresholdTie {
    /// The smallest T (the weakest hold). The default.
    #[default]
    Smallest,
    /// The largest T.
    Largest,
}

/// Default w of [`SelectionCriterion::TprAndCoherence`]: 0.01 (module docs).
pub const DEFAULT_SEGMENT_WEIGHT: f64 = 0.01;
/// Default margin the static scheme must win by: 0.005.
pub const DEFAULT_STATIC_MARGIN: f64 = 0.005;
/// Default number of standard errors the static scheme must win by: 2.
pub const DEFAULT_STATIC_Z: f64 = 2.0;

/// The weights of [`SelectionCriterion::TprAndCoherence`].
///
/// | field | default | rule |
/// |---|---|---|
/// | `segment_weight` | [`DEFAULT_SEGMENT_WEIGHT`] = 0.01 | finite, ≥ 0 |
/// | `static_margin` | [`DEFAULT_STATIC_MARGIN`] = 0.005 | finite, ≥ 0 |
/// | `static_z` | [`DEFAULT_STATIC_Z`] = 2 | finite, ≥ 0 |
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CoherenceWeights {
    /// w: TPR per unit of segments beyond the true ones, per true segment.
    pub segment_weight: f64,
    /// The static scheme must beat the best temporal one by more than this.
    pub static_margin: f64,
    /// … and by more than this many standard errors.
    pub static_z: f64,
}

impl Default for CoherenceWeights {
    fn default() -> Self {
        CoherenceWeights {
            segment_weight: DEFAULT_SEGMENT_WEIGHT,
            static_margin: DEFAULT_STATIC_MARGIN,
            static_z: DEFAULT_STATIC_Z,
        }
    }
}

/// What the selection maximises (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum SelectionCriterion {
    /// The mean path TPR of §3.4 (the dissertation; the default of
    /// [`SelectionParams`](super::SelectionParams), so that the
    /// reproduction is unchanged).
    #[default]
    Tpr,
    /// TPR less a penalty on extra segments, with the two rules of the
    /// module docs (training's default).
    TprAndCoherence(CoherenceWeights),
}

impl SelectionCriterion {
    /// Checks the weights.
    ///
    /// # Errors
    ///
    /// [`FilterError::InvalidParameter`] naming the weight.
    pub fn validate(&self) -> Result<(), FilterError> {
        if let SelectionCriterion::TprAndCoherence(w) = self {
            for (field, v) in [
                ("segment_weight", w.segment_weight),
                ("static_margin", w.static_margin),
                ("static_z", w.static_z),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(FilterError::invalid(field, v, "must be finite and ≥ 0"));
                }
            }
        }
        Ok(())
    }

    /// The score of one path.
    pub fn path_score(&self, tpr: f64, segments: usize, true_segments: usize) -> f64 {
        match self {
            SelectionCriterion::Tpr => tpr,
            SelectionCriterion::TprAndCoherence(w) => {
                let ratio = segments as f64 / true_segments.max(1) as f64;
                tpr - w.segment_weight * (ratio - 1.0).max(0.0)
            }
        }
    }
}

/// One scored candidate, as [`choose`] sees it.
#[derive(Debug, Clone)]
pub(crate) struct Scored {
    pub scheme: TransitionScheme,
    pub threshold: f64,
    /// Criterion score per path.
    pub path_scores: Vec<f64>,
    /// Mean filtered TPR over the paths.
    pub tpr: f64,
}

impl Scored {
    pub fn score(&self) -> f64 {
        mean(&self.path_scores)
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// How the winner was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StaticVerdict {
    /// Only one kind of scheme (static or temporal) was a candidate, or
    /// was eligible (the others fell below the single observation's TPR).
    NoContest,
    /// A temporal scheme won (the static one did not measurably beat it).
    Temporal,
    /// The static scheme won by more than the margin and the standard errors.
    StaticMeasurablyBetter,
    /// [`SelectionCriterion::Tpr`]: the highest score won, static or not.
    HighestScore,
}

/// Index of the winner among `candidates` (in list order), whether any was
/// eligible, and how the static rule went; `single_tpr` is the single
/// observation's mean TPR on the same paths.
pub(crate) fn choose(
    criterion: &SelectionCriterion,
    tie: ThresholdTie,
    candidates: &[Scored],
    single_tpr: f64,
) -> (usize, bool, StaticVerdict) {
    let best_of = |pick: &dyn Fn(&Scored) -> bool| -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, c) in candidates.iter().enumerate().filter(|(_, c)| pick(c)) {
            best = match best {
                None => Some(i),
                Some(b) => {
                    let (s, bs) = (c.score(), candidates[b].score());
                    let better_tie = match tie {
                        ThresholdTie::Smallest => c.threshold < candidates[b].threshold,
                        ThresholdTie::Largest => c.threshold > candidates[b].threshold,
                    };
                    if s > bs || (s == bs && better_tie) {
                        Some(i)
                    } else {
                        Some(b)
                    }
                }
            };
        }
        best
    };
    let SelectionCriterion::TprAndCoherence(w) = criterion else {
        return (
            best_of(&|_| true).unwrap_or(0),
            true,
            StaticVerdict::HighestScore,
        );
    };
    let is_static = |c: &Scored| c.scheme == TransitionScheme::Static;
    let eligible_any = candidates.iter().any(|c| c.tpr >= single_tpr);
    let eligible = |c: &Scored| !eligible_any || c.tpr >= single_tpr;
    let temporal = best_of(&|c| eligible(c) && !is_static(c));
    let fixed = best_of(&|c| eligible(c) && is_static(c));
    let chosen = match (temporal, fixed) {
        (Some(a), Some(b)) => {
            let diff: Vec<f64> = candidates[b]
                .path_scores
                .iter()
                .zip(&candidates[a].path_scores)
                .map(|(x, y)| x - y)
                .collect();
            let m = mean(&diff);
            let n = diff.len();
            let se = if n > 1 {
                (diff.iter().map(|d| (d - m).powi(2)).sum::<f64>() / (n - 1) as f64 / n as f64)
                    .sqrt()
            } else {
                f64::INFINITY
            };
            if m > w.static_margin && m > w.static_z * se {
                (b, StaticVerdict::StaticMeasurablyBetter)
            } else {
                (a, StaticVerdict::Temporal)
            }
        }
        (Some(a), None) => (a, StaticVerdict::NoContest),
        (None, Some(b)) => (b, StaticVerdict::NoContest),
        (None, None) => (0, StaticVerdict::NoContest),
    };
    (chosen.0, eligible_any, chosen.1)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scored(scheme: TransitionScheme, threshold: f64, scores: &[f64], tpr: f64) -> Scored {
        Scored {
            scheme,
            threshold,
            path_scores: scores.to_vec(),
            tpr,
        }
    }

    const W: SelectionCriterion = SelectionCriterion::TprAndCoherence(CoherenceWeights {
        segment_weight: DEFAULT_SEGMENT_WEIGHT,
        static_margin: DEFAULT_STATIC_MARGIN,
        static_z: DEFAULT_STATIC_Z,
    });

    #[test]
    fn the_penalty_counts_only_extra_segments() {
        assert_eq!(W.path_score(0.8, 11, 11), 0.8);
        assert_eq!(W.path_score(0.8, 5, 11), 0.8);
        assert!((W.path_score(0.8, 33, 11) - 0.78).abs() < 1e-12);
        assert_eq!(SelectionCriterion::Tpr.path_score(0.8, 33, 11), 0.8);
    }

    #[test]
    fn static_wins_only_by_a_measurable_margin() {
        use TransitionScheme::{AdaptiveWindow as A, Static as S};
        let tie = ThresholdTie::Smallest;
        // Static ahead by 0.003 on every path: below the margin.
        let c = [
            scored(S, 0.5, &[0.803, 0.813, 0.793], 0.8),
            scored(A, 0.5, &[0.8, 0.81, 0.79], 0.8),
        ];
        assert_eq!(choose(&W, tie, &c, 0.7), (1, true, StaticVerdict::Temporal));
        // Ahead by 0.05 on average but with a spread that makes it noise.
        let c = [
            scored(S, 0.5, &[0.95, 0.7, 0.9, 0.65], 0.8),
            scored(A, 0.5, &[0.7, 0.8, 0.65, 0.85], 0.8),
        ];
        assert_eq!(choose(&W, tie, &c, 0.7).2, StaticVerdict::Temporal);
        // Ahead by 0.05 on every path: measurable.
        let c = [
            scored(S, 0.5, &[0.85, 0.86, 0.84], 0.85),
            scored(A, 0.5, &[0.8, 0.81, 0.79], 0.8),
        ];
        assert_eq!(
            choose(&W, tie, &c, 0.7),
            (0, true, StaticVerdict::StaticMeasurablyBetter)
        );
        // The plain TPR criterion takes the highest score.
        let c = [scored(S, 0.5, &[0.803], 0.803), scored(A, 0.5, &[0.8], 0.8)];
        assert_eq!(
            choose(&SelectionCriterion::Tpr, tie, &c, 0.7),
            (0, true, StaticVerdict::HighestScore)
        );
    }

    #[test]
    fn a_candidate_below_the_single_observation_is_not_eligible() {
        use TransitionScheme::{AdaptiveWindow as A, ExpectedDwell as D};
        let tie = ThresholdTie::Smallest;
        // D has the best score (few segments) but a TPR below single's 0.75.
        let c = [
            scored(A, 0.5, &[0.76], 0.77),
            scored(D(50), 0.9, &[0.8], 0.74),
        ];
        assert_eq!(
            choose(&W, tie, &c, 0.75),
            (0, true, StaticVerdict::NoContest)
        );
        // None eligible: the best score, and it says so.
        assert_eq!(
            choose(&W, tie, &c, 0.9),
            (1, false, StaticVerdict::NoContest)
        );
        // Ties go to the smallest threshold.
        let c = [scored(A, 0.9, &[0.8], 0.8), scored(A, 0.6, &[0.8], 0.8)];
        assert_eq!(choose(&W, tie, &c, 0.7).0, 1);
    }

    #[test]
    fn weights_are_checked() {
        let bad = SelectionCriterion::TprAndCoherence(CoherenceWeights {
            segment_weight: -1.0,
            ..CoherenceWeights::default()
        });
        assert!(matches!(
            bad.validate(),
            Err(FilterError::InvalidParameter {
                field: "segment_weight",
                ..
            })
        ));
        W.validate().unwrap();
    }
}
