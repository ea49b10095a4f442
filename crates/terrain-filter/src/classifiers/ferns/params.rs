//! Hyper-parameters of the random ferns (ALGORITHMS.md §2.7), with the
//! dissertation's defaults and the A20–A23 readings as named options.

use serde::{Deserialize, Serialize};

use crate::error::{ClassifierError, invalid};

/// The binary test type (the columns of Table 5.1, E13).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FernTest {
    /// `x_u < x_v` for random `u ≠ v` (Özuysal et al.; "compare").
    Compare,
    /// Bosch et al.'s random linear test: the best of `candidates` random
    /// hyperplanes by information gain over both children (E13, E14; Table
    /// 5.1's "LDA" column).
    RandomLinear,
    /// A binary linear SVM on the test's subsample ("liblinear", §5.3.1).
    LinearSvm,
    /// Fisher's linear discriminant on the test's subsample ("Fisher-LDA"), the
    /// thesis's choice (§5.5).
    #[default]
    FisherLda,
}

/// How the ferns' leaf posteriors are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FernPosterior {
    /// "post": the mean over ferns of `p_l(j | s_l(x))`, the thesis's choice.
    #[default]
    Average,
    /// "vot": the fraction of ferns whose `p_l(· | s_l(x))` has its argmax at
    /// `j`, ties to the lowest class index (A2). A state no training row reached
    /// has the uniform prior, so such a fern votes for class 0.
    Vote,
}

/// A22: the number n_f of random features a linear test (random linear, SVM,
/// Fisher) looks at. The dissertation never gives it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeaturesPerTest {
    /// `⌈√d⌉` (3 for 6 LB features, 8 for 64 DAS bins).
    #[default]
    CeilSqrt,
    /// A fixed number, `1 ≤ n_f ≤ d`.
    Fixed(usize),
}

impl FeaturesPerTest {
    /// n_f for dimension `d` (not checked against `d`).
    pub fn resolve(self, d: usize) -> usize {
        match self {
            FeaturesPerTest::CeilSqrt => {
                let r = d.isqrt();
                if r * r == d { r } else { r + 1 }
            }
            FeaturesPerTest::Fixed(n) => n,
        }
    }
}

/// A21: the Fisher test's threshold; the dissertation gives none.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FisherThreshold {
    /// The projected midpoint `b = −wᵀ(μ₊ + μ₋)/2` of the two class means.
    #[default]
    ProjectedMidpoint,
    /// The cut of the projected subsample with the largest information gain
    /// (the random linear test's criterion).
    MaxInformationGain,
}

/// The SVM loss of the linear-SVM test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SvmLoss {
    /// L1 loss `max(0, 1 − y f)` (liblinear `-s 3`). For two classes the
    /// thesis's Crammer–Singer solver reduces to this loss (with C doubled).
    #[default]
    Hinge,
    /// L2 loss `max(0, 1 − y f)²` (liblinear `-s 1`, its default).
    SquaredHinge,
}

/// Parameters of the linear-SVM test's dual coordinate descent (Hsieh et al.
/// 2008). The bias is learnt as the weight of a constant feature 1, as
/// liblinear's `-B 1` does.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LinearSvmParams {
    /// Cost C (default 1, liblinear's).
    pub c: f64,
    /// Loss (default [`SvmLoss::Hinge`]).
    pub loss: SvmLoss,
    /// Stop when the projected-gradient spread is at most this (default 0.1,
    /// liblinear's for the dual solvers).
    pub tolerance: f64,
    /// Maximum passes over the subsample (default 1000, liblinear's).
    pub max_iter: usize,
}

impl Default for LinearSvmParams {
    fn default() -> Self {
        LinearSvmParams {
            c: 1.0,
            loss: SvmLoss::Hinge,
            tolerance: 0.1,
            max_iter: 1000,
        }
    }
}

/// Random-ferns hyper-parameters (ALGORITHMS.md §2.7). There are
/// `L = ⌈n_tests / tests_per_fern⌉` ferns of consecutive tests (E12; the last
/// one shorter if `tests_per_fern` does not divide `n_tests`); test `i`
/// (0-based) targets class `i mod k` against the rest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FernParams {
    /// n_F, the **total** number of binary tests (default 256; grid
    /// [`FernParams::N_TESTS_GRID`]).
    pub n_tests: usize,
    /// n_B, tests per fern, one of 4, 8, 16 (E11; default 8, the middle of the
    /// grid: the thesis reports no single choice).
    pub tests_per_fern: usize,
    /// n_P, positives and negatives sampled per test, with replacement if a
    /// side has fewer rows (default 100; grid [`FernParams::N_PER_SIDE_GRID`]).
    pub n_per_side: usize,
    /// Binary test type (default [`FernTest::FisherLda`]).
    pub test: FernTest,
    /// Posterior combination (default [`FernPosterior::Average`]).
    pub posterior: FernPosterior,
    /// Features per linear test (A22; default [`FeaturesPerTest::CeilSqrt`]).
    pub features_per_test: FeaturesPerTest,
    /// r, random candidates per random linear test (default 100).
    pub candidates: usize,
    /// A20: the Fisher ridge `ε = fisher_ridge · tr(Σ₊ + Σ₋)/n_f` (default 1e-6).
    pub fisher_ridge: f64,
    /// A21: the Fisher threshold (default [`FisherThreshold::ProjectedMidpoint`]).
    pub fisher_threshold: FisherThreshold,
    /// A23: the Dirichlet pseudo-count N_r of the leaf posteriors
    /// `(N_{l,s,j} + N_r)/(N_{l,s} + k·N_r)` (default 1, Özuysal et al.).
    pub prior_count: f64,
    /// The linear-SVM test's solver settings.
    pub svm: LinearSvmParams,
}

impl Default for FernParams {
    fn default() -> Self {
        FernParams {
            n_tests: 256,
            tests_per_fern: 8,
            n_per_side: 100,
            test: FernTest::FisherLda,
            posterior: FernPosterior::Average,
            features_per_test: FeaturesPerTest::CeilSqrt,
            candidates: 100,
            fisher_ridge: 1e-6,
            fisher_threshold: FisherThreshold::ProjectedMidpoint,
            prior_count: 1.0,
            svm: LinearSvmParams::default(),
        }
    }
}

impl FernParams {
    /// The n_F grid of §5.4.1: 64, 128, …, 640.
    pub const N_TESTS_GRID: [usize; 10] = [64, 128, 192, 256, 320, 384, 448, 512, 576, 640];
    /// The n_B grid (E11): the integer powers 2², 2³, 2⁴.
    pub const TESTS_PER_FERN_GRID: [usize; 3] = [4, 8, 16];
    /// The n_P grid of §5.4.1: 25, 50, …, 250.
    pub const N_PER_SIDE_GRID: [usize; 10] = [25, 50, 75, 100, 125, 150, 175, 200, 225, 250];
    /// The largest accepted n_F and n_P: far beyond the grids, a configuration
    /// mistake rather than a model.
    pub const MAX_COUNT: usize = 1 << 20;

    /// Number of ferns `⌈n_tests / tests_per_fern⌉`.
    pub fn n_ferns(&self) -> usize {
        self.n_tests.div_ceil(self.tests_per_fern.max(1))
    }

    /// Checks every field; the error names the offending one.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        if self.n_tests == 0 || self.n_tests > Self::MAX_COUNT {
            return Err(invalid(
                "n_tests",
                self.n_tests,
                "at least 1 and at most 2^20 binary tests",
            ));
        }
        if !Self::TESTS_PER_FERN_GRID.contains(&self.tests_per_fern) {
            return Err(invalid(
                "tests_per_fern",
                self.tests_per_fern,
                "one of 4, 8, 16 (E11)",
            ));
        }
        if self.n_per_side == 0 || self.n_per_side > Self::MAX_COUNT {
            return Err(invalid(
                "n_per_side",
                self.n_per_side,
                "at least 1 and at most 2^20 rows per side",
            ));
        }
        if let FeaturesPerTest::Fixed(n) = self.features_per_test
            && n == 0
        {
            return Err(invalid(
                "features_per_test",
                n,
                "at least 1 feature per test",
            ));
        }
        if self.candidates == 0 || self.candidates > Self::MAX_COUNT {
            return Err(invalid(
                "candidates",
                self.candidates,
                "at least 1 and at most 2^20 candidate tests",
            ));
        }
        if !(self.fisher_ridge.is_finite() && self.fisher_ridge > 0.0) {
            return Err(invalid(
                "fisher_ridge",
                self.fisher_ridge,
                "finite and positive",
            ));
        }
        if !(self.prior_count.is_finite() && self.prior_count > 0.0) {
            return Err(invalid(
                "prior_count",
                self.prior_count,
                "finite and positive",
            ));
        }
        if !(self.svm.c.is_finite() && self.svm.c > 0.0) {
            return Err(invalid("svm.c", self.svm.c, "finite and positive"));
        }
        if !(self.svm.tolerance.is_finite() && self.svm.tolerance > 0.0) {
            return Err(invalid(
                "svm.tolerance",
                self.svm.tolerance,
                "finite and positive",
            ));
        }
        if self.svm.max_iter == 0 {
            return Err(invalid("svm.max_iter", 0, "at least 1 pass"));
        }
        Ok(())
    }

    /// Checks the parameters against the data dimension `d`: n_f ≤ d, and 2
    /// features for the compare test.
    pub(super) fn check_dim(&self, d: usize) -> Result<(), ClassifierError> {
        if self.test == FernTest::Compare {
            if d < 2 {
                return Err(invalid(
                    "test",
                    "compare",
                    "the compare test needs at least 2 features",
                ));
            }
        } else if self.features_per_test.resolve(d) > d {
            return Err(invalid(
                "features_per_test",
                self.features_per_test.resolve(d),
                "at most the feature dimension",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_math::CheckError;

    fn field(p: FernParams) -> &'static str {
        match p.validate().unwrap_err() {
            ClassifierError::Check(CheckError::InvalidParam { field, .. }) => field,
            e => panic!("{e}"),
        }
    }

    #[test]
    fn defaults_are_the_thesis_choices_and_valid() {
        let p = FernParams::default();
        assert_eq!((p.n_tests, p.tests_per_fern, p.n_per_side), (256, 8, 100));
        assert_eq!(p.test, FernTest::FisherLda);
        assert_eq!(p.posterior, FernPosterior::Average);
        assert_eq!(p.candidates, 100);
        assert_eq!(p.fisher_ridge, 1e-6);
        assert_eq!(p.prior_count, 1.0);
        assert_eq!(p.n_ferns(), 32);
        p.validate().unwrap();
        for n in FernParams::N_TESTS_GRID {
            for b in FernParams::TESTS_PER_FERN_GRID {
                for s in FernParams::N_PER_SIDE_GRID {
                    let q = FernParams {
                        n_tests: n,
                        tests_per_fern: b,
                        n_per_side: s,
                        ..p
                    };
                    q.validate().unwrap();
                    assert_eq!(q.n_ferns(), n / b);
                }
            }
        }
        // E12: L = ⌈n_F / n_B⌉.
        let q = FernParams {
            n_tests: 10,
            tests_per_fern: 4,
            ..p
        };
        assert_eq!(q.n_ferns(), 3);
    }

    #[test]
    fn n_tests_must_be_positive_and_bounded() {
        for n in [0, FernParams::MAX_COUNT + 1] {
            let p = FernParams {
                n_tests: n,
                ..FernParams::default()
            };
            assert_eq!(field(p), "n_tests");
        }
    }

    #[test]
    fn tests_per_fern_must_be_4_8_or_16() {
        for b in [0, 1, 2, 3, 5, 12, 32] {
            let p = FernParams {
                tests_per_fern: b,
                ..FernParams::default()
            };
            assert_eq!(field(p), "tests_per_fern");
        }
    }

    #[test]
    fn n_per_side_must_be_positive_and_bounded() {
        for n in [0, FernParams::MAX_COUNT + 1] {
            let p = FernParams {
                n_per_side: n,
                ..FernParams::default()
            };
            assert_eq!(field(p), "n_per_side");
        }
    }

    #[test]
    fn fixed_features_per_test_must_be_positive_and_fit_the_dimension() {
        let p = FernParams {
            features_per_test: FeaturesPerTest::Fixed(0),
            ..FernParams::default()
        };
        assert_eq!(field(p), "features_per_test");
        let p = FernParams {
            features_per_test: FeaturesPerTest::Fixed(4),
            ..FernParams::default()
        };
        p.validate().unwrap();
        assert!(p.check_dim(4).is_ok());
        assert!(matches!(
            p.check_dim(3),
            Err(ClassifierError::Check(CheckError::InvalidParam {
                field: "features_per_test",
                ..
            }))
        ));
    }

    #[test]
    fn compare_needs_two_features() {
        let p = FernParams {
            test: FernTest::Compare,
            ..FernParams::default()
        };
        assert!(matches!(
            p.check_dim(1),
            Err(ClassifierError::Check(CheckError::InvalidParam {
                field: "test",
                ..
            }))
        ));
        assert!(p.check_dim(2).is_ok());
    }

    #[test]
    fn candidates_must_be_positive_and_bounded() {
        for n in [0, FernParams::MAX_COUNT + 1] {
            let p = FernParams {
                candidates: n,
                ..FernParams::default()
            };
            assert_eq!(field(p), "candidates");
        }
    }

    #[test]
    fn fisher_ridge_must_be_finite_and_positive() {
        for r in [0.0, -1e-6, f64::NAN, f64::INFINITY] {
            let p = FernParams {
                fisher_ridge: r,
                ..FernParams::default()
            };
            assert_eq!(field(p), "fisher_ridge");
        }
    }

    #[test]
    fn prior_count_must_be_finite_and_positive() {
        for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let p = FernParams {
                prior_count: r,
                ..FernParams::default()
            };
            assert_eq!(field(p), "prior_count");
        }
    }

    #[test]
    fn svm_settings_are_checked() {
        let base = FernParams::default();
        for c in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            let p = FernParams {
                svm: LinearSvmParams { c, ..base.svm },
                ..base
            };
            assert_eq!(field(p), "svm.c");
        }
        for tolerance in [0.0, -1.0, f64::NAN] {
            let p = FernParams {
                svm: LinearSvmParams {
                    tolerance,
                    ..base.svm
                },
                ..base
            };
            assert_eq!(field(p), "svm.tolerance");
        }
        let p = FernParams {
            svm: LinearSvmParams {
                max_iter: 0,
                ..base.svm
            },
            ..base
        };
        assert_eq!(field(p), "svm.max_iter");
    }

    #[test]
    fn features_per_test_resolves_to_the_ceiling_square_root() {
        let r = |d| FeaturesPerTest::CeilSqrt.resolve(d);
        assert_eq!(
            [r(1), r(2), r(4), r(5), r(6), r(9), r(36), r(64), r(65)],
            [1, 2, 2, 3, 3, 3, 6, 8, 9]
        );
        assert_eq!(FeaturesPerTest::Fixed(5).resolve(100), 5);
    }

    #[test]
    fn params_parse_with_defaults_and_reject_unknown_fields() {
        let p: FernParams = serde_json::from_str(
            r#"{"test": "compare", "features_per_test": {"fixed": 2}, "svm": {"c": 10.0}}"#,
        )
        .unwrap();
        assert_eq!(p.test, FernTest::Compare);
        assert_eq!(p.features_per_test, FeaturesPerTest::Fixed(2));
        assert_eq!(p.svm.c, 10.0);
        assert_eq!(p.svm.max_iter, 1000);
        assert!(serde_json::from_str::<FernParams>(r#"{"n_ferns": 3}"#).is_err());
    }
}
