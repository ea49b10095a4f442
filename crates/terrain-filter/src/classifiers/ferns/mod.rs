//! Random ferns (Özuysal, Calonder, Lepetit, Fua 2010) with the dissertation's
//! four binary tests and two posteriors (ALGORITHMS.md §2.7, §5.2.6, §5.3.1;
//! E11–E17, A20–A23).
//!
//! - n_F binary tests in total, grouped into `L = ⌈n_F/n_B⌉` ferns of n_B ∈
//!   {4, 8, 16} consecutive tests (E11, E12).
//! - Test `i` (0-based) targets class `i mod k` against the rest: it is fitted
//!   on n_P rows of that class and n_P of the others, drawn without replacement,
//!   or with replacement from a side with fewer rows.
//! - The test types ([`FernTest`]): `compare` (`x_u < x_v`), Bosch's random
//!   linear test (E13, E14), a linear SVM (hand-written dual coordinate
//!   descent), and Fisher's discriminant (A20, A21), the thesis's choice; the
//!   three linear ones look at `n_f = ⌈√d⌉` random features (A22).
//! - Fern `l` maps a window to the state `s = Σ_b bit_b·2^b` of its tests.
//!   Class counts `N_{l,s,j}` come from the **full** training set, and
//!   `p_l(j | s) = (N_{l,s,j} + 1)/(N_{l,s} + k)` (A23's Dirichlet prior with
//!   N_r = 1, [`FernParams::prior_count`]); a state no training row reached
//!   gives the uniform `1/k`.
//! - The posterior ([`FernPosterior`]) is the mean of the `p_l` ("post", the
//!   thesis's choice) or the fraction of ferns voting for each class ("vot").
//!   There is no calibration step (E17: the one §10.1 mentions is never
//!   specified).
//!
//! Tests are fitted in parallel; test `i` draws only from its own generator,
//! seeded with the `i`-th `u64` of a `ChaCha8Rng` seeded with the fit seed, so
//! the model is the same bit for bit whatever the number of rayon threads. The
//! model serialises with serde (tests flat, leaf tables sparse) and is validated
//! when deserialised.
//!
//! ```
//! use terrain_filter::classifiers::ferns::{FernParams, RandomFerns};
//! use terrain_filter::{Fit, PosteriorClassifier, TrainingSet};
//! // Two classes in the plane.
//! let x = [-2.0, -1.0, -1.5, -2.5, -1.0, -2.0, 2.0, 1.0, 1.5, 2.5, 1.0, 2.0];
//! let y = [0, 0, 0, 1, 1, 1];
//! let data = TrainingSet::new(&x, 2, &y, &[0, 0, 0, 1, 1, 1], 2)?;
//! let ferns = RandomFerns::fit(&data, &FernParams::default(), 0)?;
//! let mut p = [0.0; 2];
//! ferns.posterior(&[1.8, 1.8], &mut [], &mut p)?;
//! assert!(p[1] > p[0]);
//! # Ok::<(), terrain_filter::ClassifierError>(())
//! ```

mod compare;
mod fisher_lda;
mod leaf_tables;
mod linear_svm;
mod params;
mod random_linear;
mod test_bank;

pub use params::{
    FeaturesPerTest, FernParams, FernPosterior, FernTest, FisherThreshold, LinearSvmParams, SvmLoss,
};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::classifier::{
    ClassifierResult, Fit, PosteriorClassifier, TrainingSet, check_input, check_shape,
};
use crate::classifiers::vote::argmax_count;
use terrain_math::CheckError;

use crate::error::{ClassifierError, check_at_most};
use leaf_tables::{FernTable, build_lookup};
use test_bank::{LinearTest, Subsample, TestBank, draw_features, draw_rows, item_seeds};

/// A fitted random-ferns classifier. Build one with [`Fit::fit`] or by
/// deserialising (which runs [`RandomFerns::validate`]). `Debug` prints a
/// summary, not the tables.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FernsState")]
pub struct RandomFerns {
    params: FernParams,
    dim: usize,
    n_classes: usize,
    tests: TestBank,
    tables: Vec<FernTable>,
    /// Derived from `tables` (see [`build_lookup`]); not serialised.
    #[serde(skip_serializing)]
    lookup: Vec<u32>,
}

impl std::fmt::Debug for RandomFerns {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RandomFerns")
            .field("params", &self.params)
            .field("dim", &self.dim)
            .field("n_classes", &self.n_classes)
            .field("n_ferns", &self.tables.len())
            .field(
                "observed_states",
                &self.tables.iter().map(|t| t.states.len()).sum::<usize>(),
            )
            .finish_non_exhaustive()
    }
}

/// The serialised form, checked before it becomes a [`RandomFerns`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FernsState {
    params: FernParams,
    dim: usize,
    n_classes: usize,
    tests: TestBank,
    tables: Vec<FernTable>,
}

impl TryFrom<FernsState> for RandomFerns {
    type Error = ClassifierError;

    fn try_from(s: FernsState) -> Result<Self, Self::Error> {
        RandomFerns::assemble(s.params, s.dim, s.n_classes, s.tests, s.tables)
    }
}

/// Rows of each class, and rows of every other class, as the test sampling
/// pools.
struct Pools {
    positives: Vec<Vec<u32>>,
    negatives: Vec<Vec<u32>>,
}

impl Pools {
    fn new(data: &TrainingSet<'_>) -> Self {
        let k = data.n_classes();
        let mut positives = vec![Vec::new(); k];
        let mut negatives = vec![Vec::new(); k];
        for (i, &label) in data.y().iter().enumerate() {
            for (c, (p, n)) in positives.iter_mut().zip(&mut negatives).enumerate() {
                if c == label as usize {
                    p.push(i as u32);
                } else {
                    n.push(i as u32);
                }
            }
        }
        Pools {
            positives,
            negatives,
        }
    }
}

impl RandomFerns {
    /// Validates the parts and builds the lookup.
    fn assemble(
        params: FernParams,
        dim: usize,
        n_classes: usize,
        tests: TestBank,
        tables: Vec<FernTable>,
    ) -> Result<Self, ClassifierError> {
        let mut ferns = RandomFerns {
            params,
            dim,
            n_classes,
            tests,
            tables,
            lookup: Vec::new(),
        };
        ferns.validate_parts()?;
        ferns.lookup = build_lookup(&ferns.tables, ferns.params.tests_per_fern);
        Ok(ferns)
    }

    /// The parameters it was fitted with (the posterior may have been changed
    /// since by [`RandomFerns::with_posterior`]).
    pub fn params(&self) -> &FernParams {
        &self.params
    }

    /// Number of ferns L.
    pub fn n_ferns(&self) -> usize {
        self.tables.len()
    }

    /// Number of binary tests n_F.
    pub fn n_tests(&self) -> usize {
        self.tests.len()
    }

    /// The same ferns with another posterior: both share one fit.
    pub fn with_posterior(mut self, posterior: FernPosterior) -> Self {
        self.params.posterior = posterior;
        self
    }

    /// The tests of fern `l`.
    fn fern_tests(&self, l: usize) -> std::ops::Range<usize> {
        let nb = self.params.tests_per_fern;
        l * nb..((l + 1) * nb).min(self.params.n_tests)
    }

    fn validate_parts(&self) -> Result<(), ClassifierError> {
        self.params.validate()?;
        check_shape(self.dim, self.n_classes)?;
        self.params.check_dim(self.dim)?;
        self.tests.validate(self.params.n_tests, self.dim)?;
        if self.tables.len() != self.params.n_ferns() {
            return Err(CheckError::Length {
                what: "random ferns leaf tables",
                got: self.tables.len(),
                expected: self.params.n_ferns(),
            }
            .into());
        }
        for (l, t) in self.tables.iter().enumerate() {
            t.validate(l, self.fern_tests(l).len(), self.n_classes)?;
        }
        Ok(())
    }

    /// Checks a deserialised model: valid parameters (and n_f within the
    /// dimension), at least 2 classes and 1 feature, n_F tests with features
    /// below the dimension and finite weights, L leaf tables with states in
    /// range and `states × k` counts, and the lookup built from them.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        self.validate_parts()?;
        if self.lookup != build_lookup(&self.tables, self.params.tests_per_fern) {
            return Err(ClassifierError::Numerical {
                what: "random ferns lookup check",
                detail: "the state lookup does not match the leaf tables".into(),
            });
        }
        Ok(())
    }

    /// Writes the posterior of `x` under `kind` into `out` (length k), whatever
    /// `params().posterior` says. Checks the row like
    /// [`PosteriorClassifier::posterior`]; does not allocate.
    pub fn posterior_as(
        &self,
        kind: FernPosterior,
        x: &[f64],
        scratch: &mut [f64],
        out: &mut [f64],
    ) -> ClassifierResult<()> {
        check_input(self, x, scratch, out)?;
        let k = self.n_classes;
        let prior = self.params.prior_count;
        let stride = 1usize << self.params.tests_per_fern;
        out.fill(0.0);
        for (l, table) in self.tables.iter().enumerate() {
            let s = self.tests.state(self.fern_tests(l), x);
            let pos = self.lookup[l * stride + s] as usize;
            match (kind, pos) {
                // No training row reached s: the prior alone, uniform.
                (FernPosterior::Average, 0) => {
                    for o in out.iter_mut() {
                        *o += 1.0 / k as f64;
                    }
                }
                (FernPosterior::Average, _) => {
                    let c = table.counts(pos - 1, k);
                    let n = c.iter().map(|&v| u64::from(v)).sum::<u64>() as f64;
                    let inv = 1.0 / (n + k as f64 * prior);
                    for (o, &v) in out.iter_mut().zip(c) {
                        *o += (f64::from(v) + prior) * inv;
                    }
                }
                // The uniform prior's argmax is class 0 (A2).
                (FernPosterior::Vote, 0) => out[0] += 1.0,
                // With a common prior count the argmax of `p_l(· | s)` is the argmax of
                // the counts.
                (FernPosterior::Vote, _) => out[argmax_count(table.counts(pos - 1, k))] += 1.0,
            }
        }
        let n_ferns = self.tables.len() as f64;
        for o in out.iter_mut() {
            *o /= n_ferns;
        }
        Ok(())
    }
}

/// Fits test `i` with its own generator.
fn fit_test(
    i: usize,
    seed: u64,
    data: &TrainingSet<'_>,
    params: &FernParams,
    pools: &Pools,
) -> Result<LinearTest, ClassifierError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (x, d) = (data.x(), data.dim());
    let c = i % data.n_classes();
    let n_f = params.features_per_test.resolve(d);
    if params.test == FernTest::Compare {
        return Ok(compare::draw(&mut rng, d));
    }
    let pos = draw_rows(&mut rng, &pools.positives[c], params.n_per_side);
    let neg = draw_rows(&mut rng, &pools.negatives[c], params.n_per_side);
    match params.test {
        FernTest::Compare | FernTest::RandomLinear => Ok(random_linear::fit(
            &mut rng,
            x,
            d,
            &pos,
            &neg,
            n_f,
            params.candidates,
        )),
        FernTest::LinearSvm => {
            let features = draw_features(&mut rng, d, n_f);
            let sub = Subsample::gather(x, d, &pos, &neg, &features);
            Ok(linear_svm::fit(&sub, features, &params.svm, &mut rng))
        }
        FernTest::FisherLda => {
            let features = draw_features(&mut rng, d, n_f);
            let sub = Subsample::gather(x, d, &pos, &neg, &features);
            fisher_lda::fit(&sub, features, params.fisher_ridge, params.fisher_threshold)
        }
    }
}

impl Fit for RandomFerns {
    type Params = FernParams;

    fn fit(data: &TrainingSet<'_>, params: &FernParams, seed: u64) -> ClassifierResult<Self> {
        params.validate()?;
        params.check_dim(data.dim())?;
        check_at_most("random ferns training rows", data.len(), u32::MAX as usize)?;
        let pools = Pools::new(data);
        let seeds = item_seeds(seed, params.n_tests);
        let tests: Vec<LinearTest> = seeds
            .par_iter()
            .enumerate()
            .map(|(i, &s)| fit_test(i, s, data, params, &pools))
            .collect::<Result<_, _>>()?;
        let tests = TestBank::from_tests(&tests)?;
        let nb = params.tests_per_fern;
        let tables = (0..params.n_ferns())
            .into_par_iter()
            .map(|l| FernTable::count(&tests, data, l * nb..((l + 1) * nb).min(params.n_tests)))
            .collect();
        RandomFerns::assemble(*params, data.dim(), data.n_classes(), tests, tables)
    }
}

impl PosteriorClassifier for RandomFerns {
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
    use rand::Rng;

    use super::*;

    fn blobs() -> (Vec<f64>, Vec<u32>, Vec<u32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 0..90u32 {
            let c = i % 3;
            for f in 0..4 {
                let centre = if f == c as usize { 3.0 } else { 0.0 };
                x.push(centre + rng.random_range(-1.0..1.0));
            }
            y.push(c);
        }
        (x, y, (0..90).collect())
    }

    #[test]
    fn leaf_posteriors_use_the_dirichlet_prior_and_sum_to_one() {
        let (x, y, g) = blobs();
        let set = TrainingSet::new(&x, 4, &y, &g, 3).unwrap();
        let params = FernParams {
            n_tests: 12,
            tests_per_fern: 4,
            ..FernParams::default()
        };
        let ferns = RandomFerns::fit(&set, &params, 3).unwrap();
        ferns.validate().unwrap();
        assert_eq!(ferns.n_ferns(), 3);
        // Every training row is counted once per fern.
        for t in &ferns.tables {
            let total: u32 = t.counts.iter().sum();
            assert_eq!(total, 90);
        }
        let q = [2.5, 0.1, -0.2, 0.3];
        let mut expect = [0.0; 3];
        for l in 0..3 {
            let s = ferns.tests.state(ferns.fern_tests(l), &q);
            let t = &ferns.tables[l];
            match t.states.iter().position(|&v| v as usize == s) {
                None => expect.iter_mut().for_each(|e| *e += 1.0 / 3.0),
                Some(p) => {
                    let c = t.counts(p, 3);
                    let n: u32 = c.iter().sum();
                    for j in 0..3 {
                        expect[j] += (f64::from(c[j]) + 1.0) / (f64::from(n) + 3.0);
                    }
                }
            }
        }
        let mut p = [0.0; 3];
        ferns.posterior(&q, &mut [], &mut p).unwrap();
        for j in 0..3 {
            assert!((p[j] - expect[j] / 3.0).abs() < 1e-15, "{p:?} {expect:?}");
        }
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 4.0 * f64::EPSILON);
        assert!(p[0] > 0.5);
    }

    #[test]
    fn a_short_last_fern_and_every_test_type_fit() {
        let (x, y, g) = blobs();
        let set = TrainingSet::new(&x, 4, &y, &g, 3).unwrap();
        for test in [
            FernTest::Compare,
            FernTest::RandomLinear,
            FernTest::LinearSvm,
            FernTest::FisherLda,
        ] {
            let params = FernParams {
                n_tests: 10,
                tests_per_fern: 4,
                n_per_side: 200, // more than a class has: drawn with replacement
                test,
                ..FernParams::default()
            };
            let ferns = RandomFerns::fit(&set, &params, 0).unwrap();
            assert_eq!((ferns.n_ferns(), ferns.n_tests()), (3, 10));
            assert_eq!(ferns.fern_tests(2), 8..10);
            assert!(ferns.tables[2].states.iter().all(|&s| s < 4));
            for kind in [FernPosterior::Average, FernPosterior::Vote] {
                let mut p = [0.0; 3];
                ferns
                    .posterior_as(kind, &[0.0, 3.0, 0.0, 0.0], &mut [], &mut p)
                    .unwrap();
                assert!((p.iter().sum::<f64>() - 1.0).abs() < 4.0 * f64::EPSILON);
            }
        }
    }

    #[test]
    fn test_i_targets_class_i_mod_k() {
        // Fisher tests fitted on class c vs rest put class c on the 0 side.
        let (x, y, g) = blobs();
        let set = TrainingSet::new(&x, 4, &y, &g, 3).unwrap();
        let params = FernParams {
            n_tests: 8,
            tests_per_fern: 4,
            features_per_test: FeaturesPerTest::Fixed(4),
            ..FernParams::default()
        };
        let ferns = RandomFerns::fit(&set, &params, 0).unwrap();
        for t in 0..8 {
            let c = t % 3;
            let (mut own, mut other) = (0usize, 0usize);
            for (i, &label) in y.iter().enumerate() {
                if ferns.tests.bit(t, set.row(i)) {
                    if label as usize == c {
                        own += 1;
                    } else {
                        other += 1;
                    }
                }
            }
            assert!(
                own <= 2 && other >= 55,
                "test {t}: {own} own, {other} other"
            );
        }
    }
}
