//! Hyper-parameters of the random forest (ALGORITHMS.md §2.6), with the
//! dissertation's defaults and the A18/A19 readings as named options.

use serde::{Deserialize, Serialize};

use crate::error::{ClassifierError, invalid};

/// How the class posterior is read off the leaves the window reaches
/// (ALGORITHMS.md §2.6). `f_j` is the count of training rows of class `j` in a
/// tree's leaf, `k` the number of classes, `n_T` the number of trees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForestPosterior {
    /// F: the mean over trees of the relative leaf frequency `f_j / Σ f`.
    Frequency,
    /// L: the mean over trees of the Laplace estimate `(1 + f_j) / (k + Σ f)`;
    /// never 0 ("lap" in the tables).
    Laplace,
    /// V: the fraction of trees whose leaf argmax is `j` (ties to the lowest
    /// class index, A2), with the `argmax` / `k*` of E10 ("vot" in the tables).
    /// The dissertation's choice (§5.5).
    #[default]
    Vote,
}

/// A18: the rows each tree is grown on. The dissertation is silent; Breiman
/// (2001) grows every tree on a bootstrap sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TreeSample {
    /// `n` rows drawn with replacement from the `n` training rows (Breiman 2001).
    #[default]
    Bootstrap,
    /// Every training row once; the trees then differ only by their feature draws.
    FullSet,
}

/// A19: which rows give the leaf class counts `f(t_j, x, k*)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeafCounts {
    /// Drop the full training set through each grown tree: the dissertation's
    /// "estimation examples identical to the training examples" (Breiman 1996,
    /// 2001). Every leaf holds at least the in-bag rows it was grown from.
    #[default]
    FullTrainingSet,
    /// The rows the tree was grown on, with their bootstrap multiplicities
    /// (what scikit-learn's `predict_proba` averages).
    InBag,
}

/// Random-forest hyper-parameters. Trees are grown to purity (minimum leaf size
/// 1, no pruning), trying `⌊√d⌋` random features per split and the
/// Gini-decrease-maximising threshold; these are fixed by §2.6, not options.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ForestParams {
    /// Number of trees n_T (default 100; the grid is [`ForestParams::N_TREES_GRID`]).
    pub n_trees: usize,
    /// Posterior read-out (default [`ForestPosterior::Vote`], the thesis's choice).
    pub posterior: ForestPosterior,
    /// Rows each tree is grown on (A18; default [`TreeSample::Bootstrap`]).
    pub sample: TreeSample,
    /// Rows that give the leaf class counts (A19; default
    /// [`LeafCounts::FullTrainingSet`]).
    pub leaf_counts: LeafCounts,
}

impl Default for ForestParams {
    fn default() -> Self {
        ForestParams {
            n_trees: 100,
            posterior: ForestPosterior::Vote,
            sample: TreeSample::Bootstrap,
            leaf_counts: LeafCounts::FullTrainingSet,
        }
    }
}

impl ForestParams {
    /// The n_T grid of §5.4.1: 25, 50, …, 250.
    pub const N_TREES_GRID: [usize; 10] = [25, 50, 75, 100, 125, 150, 175, 200, 225, 250];

    /// The largest accepted number of trees: a forest a thousand times the
    /// grid's largest is a configuration mistake, not a model.
    pub const MAX_TREES: usize = 1 << 20;

    /// Checks every field; the error names the offending one.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        if self.n_trees == 0 || self.n_trees > Self::MAX_TREES {
            return Err(invalid(
                "n_trees",
                self.n_trees,
                "at least 1 and at most 2^20 trees",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_math::CheckError;

    #[test]
    fn defaults_are_the_thesis_choices_and_valid() {
        let p = ForestParams::default();
        assert_eq!(p.n_trees, 100);
        assert_eq!(p.posterior, ForestPosterior::Vote);
        assert_eq!(p.sample, TreeSample::Bootstrap);
        assert_eq!(p.leaf_counts, LeafCounts::FullTrainingSet);
        assert!(p.validate().is_ok());
        for n in ForestParams::N_TREES_GRID {
            assert!(ForestParams { n_trees: n, ..p }.validate().is_ok());
        }
    }

    #[test]
    fn n_trees_must_be_positive_and_bounded() {
        for n in [0, ForestParams::MAX_TREES + 1] {
            let e = ForestParams {
                n_trees: n,
                ..ForestParams::default()
            }
            .validate()
            .unwrap_err();
            assert!(
                matches!(
                    e,
                    ClassifierError::Check(CheckError::InvalidParam {
                        field: "n_trees",
                        ..
                    })
                ),
                "{e}"
            );
        }
    }

    #[test]
    fn params_parse_with_defaults_and_reject_unknown_fields() {
        let p: ForestParams = serde_json::from_str(r#"{"posterior": "laplace"}"#).unwrap();
        assert_eq!(p.posterior, ForestPosterior::Laplace);
        assert_eq!(p.n_trees, 100);
        assert!(serde_json::from_str::<ForestParams>(r#"{"trees": 3}"#).is_err());
    }
}
