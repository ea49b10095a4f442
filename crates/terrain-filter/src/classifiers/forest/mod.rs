//! Random forest (Breiman 2001) with the dissertation's three posterior
//! read-outs F, L and V (ALGORITHMS.md §2.6, E10, A18, A19).
//!
//! - n_T trees, each grown on a bootstrap sample of the training rows (A18,
//!   [`TreeSample`]), trying `m = ⌊√d⌋` random features per split (2 for 6 LB
//!   features, 8 for 64 DAS bins) and the exact Gini-decrease-maximising
//!   threshold, grown to purity (minimum leaf size 1, no pruning).
//! - Leaf class counts come from dropping the **full training set** through each
//!   grown tree (A19, [`LeafCounts`]), the dissertation's "estimation examples
//!   identical to the training examples".
//! - The posterior ([`ForestPosterior`]) is F (mean relative leaf frequency), L
//!   (mean Laplace estimate `(1+f)/(k+Σf)`, never 0) or V (fraction of trees
//!   whose leaf argmax is the class, E10), V being the thesis's choice.
//!
//! Trees are flat pre-order node arrays (16 bytes a node, left child adjacent);
//! the model serialises with serde and is validated when deserialised. The
//! per-window path walks 8 trees in lockstep without data-dependent branches
//! (`flat.rs`), so that 100 trees cost about 100 node loads per level of depth
//! in flight together rather than 100 serial chains of mispredicted branches.
//! Training
//! runs in parallel over trees; tree `t` draws only from its own generator,
//! seeded with the `t`-th `u64` of a `ChaCha8Rng` seeded with the fit seed, so
//! the model is the same bit for bit whatever the number of rayon threads.
//!
//! ```
//! use terrain_filter::classifiers::forest::{ForestParams, RandomForest};
//! use terrain_filter::{Fit, PosteriorClassifier, TrainingSet};
//! // Two classes on a line.
//! let x = [-2.0, -1.5, -1.0, 1.0, 1.5, 2.0];
//! let y = [0, 0, 0, 1, 1, 1];
//! let data = TrainingSet::new(&x, 1, &y, &[0, 0, 0, 1, 1, 1], 2)?;
//! let forest = RandomForest::fit(&data, &ForestParams::default(), 0)?;
//! let mut p = [0.0; 2];
//! forest.posterior(&[1.2], &mut [], &mut p)?;
//! assert!(p[1] > p[0]);
//! # Ok::<(), terrain_filter::ClassifierError>(())
//! ```

mod flat;
mod params;
mod tree;

pub use params::{ForestParams, ForestPosterior, LeafCounts, TreeSample};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::classifier::{
    ClassifierResult, Fit, PosteriorClassifier, TrainingSet, check_input, check_shape,
};
use terrain_math::CheckError;

use crate::error::{ClassifierError, check_at_most};
use flat::Flat;
use tree::Tree;

/// A fitted random forest. Build one with [`Fit::fit`] or by deserialising
/// (which runs [`RandomForest::validate`]). `Debug` prints a summary, not the
/// nodes.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ForestState")]
pub struct RandomForest {
    params: ForestParams,
    dim: usize,
    n_classes: usize,
    trees: Vec<Tree>,
    /// Derived from `trees` (see `flat.rs`); not serialised.
    #[serde(skip_serializing)]
    flat: Flat,
}

impl std::fmt::Debug for RandomForest {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RandomForest")
            .field("params", &self.params)
            .field("dim", &self.dim)
            .field("n_classes", &self.n_classes)
            .field("n_nodes", &self.n_nodes())
            .finish_non_exhaustive()
    }
}

/// The serialised form, checked before it becomes a [`RandomForest`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ForestState {
    params: ForestParams,
    dim: usize,
    n_classes: usize,
    trees: Vec<Tree>,
}

impl TryFrom<ForestState> for RandomForest {
    type Error = ClassifierError;

    fn try_from(s: ForestState) -> Result<Self, Self::Error> {
        RandomForest::assemble(s.params, s.dim, s.n_classes, s.trees)
    }
}

impl RandomForest {
    /// Validates the parts and builds the per-window form.
    fn assemble(
        params: ForestParams,
        dim: usize,
        n_classes: usize,
        trees: Vec<Tree>,
    ) -> Result<Self, ClassifierError> {
        let mut forest = RandomForest {
            params,
            dim,
            n_classes,
            trees,
            flat: Flat::default(),
        };
        forest.validate_parts()?;
        forest.flat = Flat::new(&forest.trees, n_classes);
        Ok(forest)
    }

    /// The parameters it was fitted with (the posterior read-out may have been
    /// changed since by [`RandomForest::with_posterior`]).
    pub fn params(&self) -> &ForestParams {
        &self.params
    }

    /// Number of trees.
    pub fn n_trees(&self) -> usize {
        self.trees.len()
    }

    /// Total number of nodes over all trees.
    pub fn n_nodes(&self) -> usize {
        self.trees.iter().map(Tree::n_nodes).sum()
    }

    /// Total number of leaves over all trees.
    pub fn n_leaves(&self) -> usize {
        self.trees.iter().map(|t| t.n_leaves(self.n_classes)).sum()
    }

    /// The same trees with another posterior read-out: the three read-outs
    /// share one fit, so a grid over them needs no refitting.
    pub fn with_posterior(mut self, posterior: ForestPosterior) -> Self {
        self.params.posterior = posterior;
        self
    }

    /// Checks a deserialised forest: valid parameters, at least 2 classes and 1
    /// feature, `n_trees` trees, and every tree well formed (features below the
    /// dimension, finite thresholds, child indices in range and forming a tree,
    /// `n_leaves × k` counts, no empty leaf).
    pub fn validate(&self) -> Result<(), ClassifierError> {
        self.validate_parts()?;
        if self.flat != Flat::new(&self.trees, self.n_classes) {
            return Err(ClassifierError::Numerical {
                what: "random forest check",
                detail: "the per-window form does not match the trees".into(),
            });
        }
        Ok(())
    }

    fn validate_parts(&self) -> Result<(), ClassifierError> {
        self.params.validate()?;
        check_shape(self.dim, self.n_classes)?;
        if self.trees.len() != self.params.n_trees {
            return Err(CheckError::Length {
                what: "random forest trees",
                got: self.trees.len(),
                expected: self.params.n_trees,
            }
            .into());
        }
        for (i, t) in self.trees.iter().enumerate() {
            t.validate(i, self.dim, self.n_classes)?;
        }
        // The per-window form indexes all nodes and leaves with u32.
        let nodes = self.n_nodes();
        check_at_most("random forest nodes", nodes, u32::MAX as usize)?;
        Ok(())
    }

    /// Writes the posterior of `x` under read-out `kind` into `out` (length k),
    /// whatever `params().posterior` says. Checks the row like
    /// [`PosteriorClassifier::posterior`]; does not allocate.
    pub fn posterior_as(
        &self,
        kind: ForestPosterior,
        x: &[f64],
        scratch: &mut [f64],
        out: &mut [f64],
    ) -> ClassifierResult<()> {
        check_input(self, x, scratch, out)?;
        let k = self.n_classes;
        out.fill(0.0);
        match kind {
            ForestPosterior::Frequency => self.flat.for_each_leaf(x, k, |f| {
                // Σf ≥ 1: validated (every leaf holds a row).
                let inv = 1.0 / f.iter().map(|&c| u64::from(c)).sum::<u64>() as f64;
                for (o, &c) in out.iter_mut().zip(f) {
                    *o += f64::from(c) * inv;
                }
            }),
            ForestPosterior::Laplace => self.flat.for_each_leaf(x, k, |f| {
                let sum = f.iter().map(|&c| u64::from(c)).sum::<u64>() as f64;
                let inv = 1.0 / (k as f64 + sum);
                for (o, &c) in out.iter_mut().zip(f) {
                    *o += (1.0 + f64::from(c)) * inv;
                }
            }),
            ForestPosterior::Vote => self.flat.for_each_vote(x, |class| out[class] += 1.0),
        }
        let n_t = self.trees.len() as f64;
        for o in out.iter_mut() {
            *o /= n_t;
        }
        Ok(())
    }
}

impl Fit for RandomForest {
    type Params = ForestParams;

    fn fit(data: &TrainingSet<'_>, params: &ForestParams, seed: u64) -> ClassifierResult<Self> {
        params.validate()?;
        // Row and node indices are u32 (a tree has at most 2n − 1 nodes).
        check_at_most("random forest training rows", data.len(), (1 << 31) - 1)?;
        let m = data.dim().isqrt().max(1);
        let mut master = ChaCha8Rng::seed_from_u64(seed);
        let seeds: Vec<u64> = (0..params.n_trees).map(|_| master.random()).collect();
        let trees = seeds
            .par_iter()
            .map(|&s| tree::grow_tree(data, params, m, s))
            .collect();
        RandomForest::assemble(*params, data.dim(), data.n_classes(), trees)
    }
}

impl PosteriorClassifier for RandomForest {
    fn n_classes(&self) -> usize {
        self.n_classes
    }

    fn dim(&self) -> usize {
        self.dim
    }

    fn posterior(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) -> ClassifierResult<()> {
        self.posterior_as(self.params.posterior, x, scratch, out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::classifiers::vote::argmax_count;

    /// Three overlapping 2-D classes, deterministic.
    fn data() -> (Vec<f64>, Vec<u32>, Vec<u32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut x = Vec::new();
        let mut y = Vec::new();
        for i in 0..150u32 {
            let c = i % 3;
            x.push(f64::from(c) + rng.random_range(-1.0..1.0));
            x.push(rng.random_range(-1.0..1.0) * f64::from(c + 1));
            y.push(c);
        }
        let g = (0..150).collect();
        (x, y, g)
    }

    #[test]
    fn every_read_out_sums_to_one_and_laplace_is_never_zero() {
        let (x, y, g) = data();
        let set = TrainingSet::new(&x, 2, &y, &g, 3).unwrap();
        let forest = RandomForest::fit(
            &set,
            &ForestParams {
                n_trees: 20,
                ..ForestParams::default()
            },
            1,
        )
        .unwrap();
        forest.validate().unwrap();
        let mut p = [0.0; 3];
        for q in [[0.0, 0.0], [5.0, -5.0], [1.0, 0.3], [-100.0, 100.0]] {
            for kind in [
                ForestPosterior::Frequency,
                ForestPosterior::Laplace,
                ForestPosterior::Vote,
            ] {
                forest.posterior_as(kind, &q, &mut [], &mut p).unwrap();
                let s: f64 = p.iter().sum();
                assert!((s - 1.0).abs() <= 4.0 * f64::EPSILON, "{kind:?} {p:?}");
                assert!(p.iter().all(|&v| v >= 0.0));
                if kind == ForestPosterior::Laplace {
                    assert!(p.iter().all(|&v| v > 0.0), "{p:?}");
                }
            }
        }
    }

    #[test]
    fn vote_counts_trees_by_leaf_argmax() {
        let (x, y, g) = data();
        let set = TrainingSet::new(&x, 2, &y, &g, 3).unwrap();
        let forest = RandomForest::fit(
            &set,
            &ForestParams {
                n_trees: 7,
                ..ForestParams::default()
            },
            5,
        )
        .unwrap();
        let q = [0.7, 0.1];
        let mut votes = [0usize; 3];
        for t in &forest.trees {
            votes[argmax_count(t.leaf_counts(t.leaf(&q), 3))] += 1;
        }
        let mut p = [0.0; 3];
        forest.posterior(&q, &mut [], &mut p).unwrap();
        for j in 0..3 {
            assert_eq!(p[j], votes[j] as f64 / 7.0);
        }
    }

    #[test]
    fn lockstep_walk_reaches_the_same_leaves_as_the_tree_walk() {
        let (x, y, g) = data();
        let set = TrainingSet::new(&x, 2, &y, &g, 3).unwrap();
        // 13 trees: one full lockstep group and a padded one.
        let forest = RandomForest::fit(
            &set,
            &ForestParams {
                n_trees: 13,
                ..ForestParams::default()
            },
            8,
        )
        .unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut p = [0.0; 3];
        for i in 0..500 {
            let q = if i < 10 {
                [f64::MAX / 5.0 * (i as f64 - 5.0), -f64::MIN_POSITIVE]
            } else {
                [rng.random_range(-3.0..5.0), rng.random_range(-4.0..4.0)]
            };
            let mut oracle: Vec<&[u32]> = forest
                .trees
                .iter()
                .map(|t| t.leaf_counts(t.leaf(&q), 3))
                .collect();
            let mut walked: Vec<&[u32]> = Vec::new();
            forest.flat.for_each_leaf(&q, 3, |c| walked.push(c));
            oracle.sort_unstable();
            walked.sort_unstable();
            assert_eq!(oracle, walked);
            // F in tree order, against the lockstep order: a sum of 13 terms.
            let mut f = [0.0; 3];
            for t in &forest.trees {
                let c = t.leaf_counts(t.leaf(&q), 3);
                let n: u32 = c.iter().sum();
                for j in 0..3 {
                    f[j] += f64::from(c[j]) / f64::from(n);
                }
            }
            forest
                .posterior_as(ForestPosterior::Frequency, &q, &mut [], &mut p)
                .unwrap();
            for j in 0..3 {
                assert!((p[j] - f[j] / 13.0).abs() <= 16.0 * f64::EPSILON);
            }
        }
    }

    #[test]
    fn in_bag_counts_sum_to_the_bootstrap_size_and_full_counts_to_n() {
        let (x, y, g) = data();
        let set = TrainingSet::new(&x, 2, &y, &g, 3).unwrap();
        for (counts, expect) in [(LeafCounts::InBag, 150), (LeafCounts::FullTrainingSet, 150)] {
            let forest = RandomForest::fit(
                &set,
                &ForestParams {
                    n_trees: 3,
                    leaf_counts: counts,
                    ..ForestParams::default()
                },
                2,
            )
            .unwrap();
            for t in &forest.trees {
                let total: u32 = (0..t.n_leaves(3)).flat_map(|l| t.leaf_counts(l, 3)).sum();
                assert_eq!(total, expect);
            }
        }
    }

    #[test]
    fn full_set_trees_fit_the_training_rows_exactly() {
        let (x, y, g) = data();
        let set = TrainingSet::new(&x, 2, &y, &g, 3).unwrap();
        let forest = RandomForest::fit(
            &set,
            &ForestParams {
                n_trees: 5,
                sample: TreeSample::FullSet,
                posterior: ForestPosterior::Frequency,
                ..ForestParams::default()
            },
            0,
        )
        .unwrap();
        // No duplicate rows, so every grown tree is pure on every training row.
        let mut p = [0.0; 3];
        for i in 0..set.len() {
            forest.posterior(set.row(i), &mut [], &mut p).unwrap();
            assert_eq!(p[y[i] as usize], 1.0);
        }
    }
}
