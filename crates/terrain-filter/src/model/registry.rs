//! Every classifier behind one enum: its kind, its hyper-parameters, the
//! §5.4.1 grids (full, and a documented coarser default), fitting, and the
//! fitted model that the model file stores and the engine runs.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::classifier::{ClassifierResult, Fit, PosteriorClassifier, TrainingSet};
use crate::classifiers::ferns::{FernParams, RandomFerns};
use crate::classifiers::forest::{ForestParams, RandomForest};
use crate::classifiers::gmm::{GmmClassifier, GmmParams};
use crate::classifiers::knn::{KnnClassifier, KnnParams};
use crate::classifiers::mlp::{MlpClassifier, MlpParams};
use crate::classifiers::pnn::{PnnClassifier, PnnParams};
use crate::classifiers::svm::{Gamma, Svm, SvmParams};
use crate::error::ClassifierError;

/// Which classifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ClassifierKind {
    /// RBF C-SVC, one-vs-one, Platt + Wu–Lin–Weng coupling (§2.1).
    Svm,
    /// One-hidden-layer tanh MLP with softmax outputs (§2.2).
    Mlp,
    /// Exact k nearest neighbours (§2.3).
    Knn,
    /// Probabilistic neural network (§2.4).
    Pnn,
    /// One full-covariance Gaussian per class (§2.5).
    Gmm,
    /// Random forest (§2.6).
    Forest,
    /// Random ferns (§2.7).
    Ferns,
}

impl ClassifierKind {
    /// Every kind, in the dissertation's table order.
    pub const ALL: [ClassifierKind; 7] = [
        ClassifierKind::Svm,
        ClassifierKind::Mlp,
        ClassifierKind::Knn,
        ClassifierKind::Pnn,
        ClassifierKind::Gmm,
        ClassifierKind::Forest,
        ClassifierKind::Ferns,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            ClassifierKind::Svm => "svm",
            ClassifierKind::Mlp => "mlp",
            ClassifierKind::Knn => "knn",
            ClassifierKind::Pnn => "pnn",
            ClassifierKind::Gmm => "gmm",
            ClassifierKind::Forest => "forest",
            ClassifierKind::Ferns => "ferns",
        }
    }

    /// The documented default hyper-parameters of this kind (each classifier's
    /// `XxxParams::default()`), used where no grid search is run.
    pub fn default_params(self) -> ClassifierParams {
        match self {
            ClassifierKind::Svm => ClassifierParams::Svm(SvmParams::default()),
            ClassifierKind::Mlp => ClassifierParams::Mlp(MlpParams::default()),
            ClassifierKind::Knn => ClassifierParams::Knn(KnnParams::default()),
            ClassifierKind::Pnn => ClassifierParams::Pnn(PnnParams::default()),
            ClassifierKind::Gmm => ClassifierParams::Gmm(GmmParams::default()),
            ClassifierKind::Forest => ClassifierParams::Forest(ForestParams::default()),
            ClassifierKind::Ferns => ClassifierParams::Ferns(FernParams::default()),
        }
    }

    /// Parses a comma-separated list of kinds; `all` gives every kind.
    pub fn parse_list(text: &str) -> Result<Vec<ClassifierKind>, ClassifierError> {
        if text.trim() == "all" {
            return Ok(ClassifierKind::ALL.to_vec());
        }
        text.split(',').map(|t| t.trim().parse()).collect()
    }

    /// The grid of hyper-parameters to search.
    ///
    /// [`Grid::Full`] is the dissertation's §5.4.1 grid. [`Grid::Default`] is a
    /// coarser one that spans the same ranges with a fraction of the points, so
    /// that training on all of BorealTC takes minutes, not hours:
    ///
    /// | kind | default grid | full grid |
    /// |---|---|---|
    /// | svm | γ ∈ {0.001, 0.01, 0.1, 1} × C ∈ {1, 10, 100} | γ ∈ 10^linspace(−4, 1, 32) × C ∈ 10^linspace(−2, 2, 16) |
    /// | mlp | n_hidden ∈ {8, 16, 24} | {8, 12, 16, 20, 24} |
    /// | knn | k ∈ {1, 3, 5, 9, 15, 25} | 1..=32 |
    /// | pnn | σ ∈ 10^linspace(−3, 2, 11) | 10^linspace(−3, 2, 64) |
    /// | gmm | (none) | (none) |
    /// | forest | n_T ∈ {50, 100, 200} | 25..=250 step 25 |
    /// | ferns | n_F ∈ {256, 512} × n_B ∈ {4, 8} (n_P = 100) | n_F 64..=640 step 64 × n_B {4, 8, 16} × n_P 25..=250 step 25 |
    ///
    /// The default SVM grid reaches down to γ = 0.001 because γ = 0.01, its
    /// former lowest value, was chosen in all five folds of another robot's
    /// data set (issue 12); training reports a choice on an edge of the grid
    /// ([`ClassifierParams::coordinates`]).
    pub fn grid(self, grid: Grid) -> Vec<ClassifierParams> {
        let full = grid == Grid::Full;
        match self {
            ClassifierKind::Svm => {
                let (gammas, cs) = if full {
                    (linspace_pow10(-4.0, 1.0, 32), linspace_pow10(-2.0, 2.0, 16))
                } else {
                    (vec![0.001, 0.01, 0.1, 1.0], vec![1.0, 10.0, 100.0])
                };
                let mut v = vec![];
                for &gamma in &gammas {
                    for &c in &cs {
                        v.push(ClassifierParams::Svm(SvmParams {
                            c,
                            gamma: Gamma::Value(gamma),
                            ..SvmParams::default()
                        }));
                    }
                }
                v
            }
            ClassifierKind::Mlp => {
                let hidden: Vec<usize> = if full {
                    vec![8, 12, 16, 20, 24]
                } else {
                    vec![8, 16, 24]
                };
                hidden
                    .into_iter()
                    .map(|n_hidden| {
                        ClassifierParams::Mlp(MlpParams {
                            n_hidden,
                            ..MlpParams::default()
                        })
                    })
                    .collect()
            }
            ClassifierKind::Knn => {
                let ks: Vec<usize> = if full {
                    (1..=32).collect()
                } else {
                    vec![1, 3, 5, 9, 15, 25]
                };
                ks.into_iter()
                    .map(|k| {
                        ClassifierParams::Knn(KnnParams {
                            k,
                            ..KnnParams::default()
                        })
                    })
                    .collect()
            }
            ClassifierKind::Pnn => linspace_pow10(-3.0, 2.0, if full { 64 } else { 11 })
                .into_iter()
                .map(|sigma| ClassifierParams::Pnn(PnnParams { sigma }))
                .collect(),
            ClassifierKind::Gmm => vec![ClassifierParams::Gmm(GmmParams::default())],
            ClassifierKind::Forest => {
                let trees: Vec<usize> = if full {
                    (1..=10).map(|i| 25 * i).collect()
                } else {
                    vec![50, 100, 200]
                };
                trees
                    .into_iter()
                    .map(|n_trees| {
                        ClassifierParams::Forest(ForestParams {
                            n_trees,
                            ..ForestParams::default()
                        })
                    })
                    .collect()
            }
            ClassifierKind::Ferns => {
                let (n_f, n_b, n_p): (Vec<usize>, Vec<usize>, Vec<usize>) = if full {
                    (
                        (1..=10).map(|i| 64 * i).collect(),
                        vec![4, 8, 16],
                        (1..=10).map(|i| 25 * i).collect(),
                    )
                } else {
                    (vec![256, 512], vec![4, 8], vec![100])
                };
                let mut v = vec![];
                for &n_tests in &n_f {
                    for &tests_per_fern in &n_b {
                        for &n_per_side in &n_p {
                            v.push(ClassifierParams::Ferns(FernParams {
                                n_tests,
                                tests_per_fern,
                                n_per_side,
                                ..FernParams::default()
                            }));
                        }
                    }
                }
                v
            }
        }
    }
}

/// `count` values 10^x for x evenly spaced from `lo` to `hi` (numpy's
/// `10 ** linspace(lo, hi, count)`).
pub fn linspace_pow10(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    match count {
        0 => vec![],
        1 => vec![10f64.powf(lo)],
        _ => (0..count)
            .map(|i| 10f64.powf(lo + (hi - lo) * i as f64 / (count - 1) as f64))
            .collect(),
    }
}

impl fmt::Display for ClassifierKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for ClassifierKind {
    type Err = ClassifierError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ClassifierKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                crate::error::invalid(
                    "classifier",
                    s,
                    "one of svm, mlp, knn, pnn, gmm, forest, ferns",
                )
            })
    }
}

/// Which hyper-parameter grid a search uses; see [`ClassifierKind::grid`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grid {
    /// The documented coarser grid (the default).
    #[default]
    Default,
    /// The dissertation's §5.4.1 grid.
    Full,
}

impl FromStr for Grid {
    type Err = ClassifierError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "default" => Ok(Grid::Default),
            "full" => Ok(Grid::Full),
            _ => Err(crate::error::invalid("grid", s, "default or full")),
        }
    }
}

/// The hyper-parameters of one classifier.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "params", rename_all = "lowercase")]
pub enum ClassifierParams {
    /// SVM.
    Svm(SvmParams),
    /// MLP.
    Mlp(MlpParams),
    /// k-NN.
    Knn(KnnParams),
    /// PNN.
    Pnn(PnnParams),
    /// GMM classifier.
    Gmm(GmmParams),
    /// Random forest.
    Forest(ForestParams),
    /// Random ferns.
    Ferns(FernParams),
}

impl ClassifierParams {
    /// The kind.
    pub fn kind(&self) -> ClassifierKind {
        match self {
            ClassifierParams::Svm(_) => ClassifierKind::Svm,
            ClassifierParams::Mlp(_) => ClassifierKind::Mlp,
            ClassifierParams::Knn(_) => ClassifierKind::Knn,
            ClassifierParams::Pnn(_) => ClassifierKind::Pnn,
            ClassifierParams::Gmm(_) => ClassifierKind::Gmm,
            ClassifierParams::Forest(_) => ClassifierKind::Forest,
            ClassifierParams::Ferns(_) => ClassifierKind::Ferns,
        }
    }

    /// Validates the parameters of whichever kind.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        match self {
            ClassifierParams::Svm(p) => p.validate(),
            ClassifierParams::Mlp(p) => p.validate(),
            ClassifierParams::Knn(p) => p.validate(),
            ClassifierParams::Pnn(p) => p.validate(),
            ClassifierParams::Gmm(p) => p.validate(),
            ClassifierParams::Forest(p) => p.validate(),
            ClassifierParams::Ferns(p) => p.validate(),
        }
    }

    /// A one-line summary of the searched hyper-parameters (`C=10 gamma=0.1`).
    pub fn summary(&self) -> String {
        match self {
            ClassifierParams::Svm(p) => match p.gamma {
                Gamma::Value(g) => format!("C={} gamma={g}", p.c),
                Gamma::InverseDim => format!("C={} gamma=1/d", p.c),
            },
            ClassifierParams::Mlp(p) => format!("n_hidden={}", p.n_hidden),
            ClassifierParams::Knn(p) => format!("k={}", p.k),
            ClassifierParams::Pnn(p) => format!("sigma={}", p.sigma),
            ClassifierParams::Gmm(p) => format!("ridge={} var_floor={}", p.ridge, p.var_floor),
            ClassifierParams::Forest(p) => {
                format!("n_trees={} posterior={:?}", p.n_trees, p.posterior)
            }
            ClassifierParams::Ferns(p) => format!(
                "n_F={} n_B={} n_P={} test={:?} posterior={:?}",
                p.n_tests, p.tests_per_fern, p.n_per_side, p.test, p.posterior
            ),
        }
    }

    /// The numeric hyper-parameters a grid searches, by name (what
    /// [`grid_edges`](crate::model_selection::grid_edges) compares across a
    /// grid). γ = 1/d has no fixed value and is left out.
    pub fn coordinates(&self) -> Vec<(&'static str, f64)> {
        match self {
            ClassifierParams::Svm(p) => match p.gamma {
                Gamma::Value(g) => vec![("C", p.c), ("gamma", g)],
                Gamma::InverseDim => vec![("C", p.c)],
            },
            ClassifierParams::Mlp(p) => vec![("n_hidden", p.n_hidden as f64)],
            ClassifierParams::Knn(p) => vec![("k", p.k as f64)],
            ClassifierParams::Pnn(p) => vec![("sigma", p.sigma)],
            ClassifierParams::Gmm(_) => vec![],
            ClassifierParams::Forest(p) => vec![("n_trees", p.n_trees as f64)],
            ClassifierParams::Ferns(p) => vec![
                ("n_F", p.n_tests as f64),
                ("n_B", p.tests_per_fern as f64),
                ("n_P", p.n_per_side as f64),
            ],
        }
    }

    /// Fits the classifier on `data` with `seed`.
    pub fn fit(
        &self,
        data: &TrainingSet<'_>,
        seed: u64,
    ) -> Result<ClassifierModel, ClassifierError> {
        Ok(match self {
            ClassifierParams::Svm(p) => ClassifierModel::Svm(Svm::fit(data, p, seed)?),
            ClassifierParams::Mlp(p) => ClassifierModel::Mlp(MlpClassifier::fit(data, p, seed)?),
            ClassifierParams::Knn(p) => ClassifierModel::Knn(KnnClassifier::fit(data, p, seed)?),
            ClassifierParams::Pnn(p) => ClassifierModel::Pnn(PnnClassifier::fit(data, p, seed)?),
            ClassifierParams::Gmm(p) => ClassifierModel::Gmm(GmmClassifier::fit(data, p, seed)?),
            ClassifierParams::Forest(p) => {
                ClassifierModel::Forest(RandomForest::fit(data, p, seed)?)
            }
            ClassifierParams::Ferns(p) => ClassifierModel::Ferns(RandomFerns::fit(data, p, seed)?),
        })
    }
}

/// A fitted classifier of any kind.
#[derive(Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", content = "state", rename_all = "lowercase")]
pub enum ClassifierModel {
    /// SVM.
    Svm(Svm),
    /// MLP.
    Mlp(MlpClassifier),
    /// k-NN.
    Knn(KnnClassifier),
    /// PNN.
    Pnn(PnnClassifier),
    /// GMM classifier.
    Gmm(GmmClassifier),
    /// Random forest.
    Forest(RandomForest),
    /// Random ferns.
    Ferns(RandomFerns),
}

impl fmt::Debug for ClassifierModel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "ClassifierModel::{}(d={}, k={})",
            self.kind(),
            self.dim(),
            self.n_classes()
        )
    }
}

macro_rules! each_model {
    ($self:expr, $m:ident => $body:expr) => {
        match $self {
            ClassifierModel::Svm($m) => $body,
            ClassifierModel::Mlp($m) => $body,
            ClassifierModel::Knn($m) => $body,
            ClassifierModel::Pnn($m) => $body,
            ClassifierModel::Gmm($m) => $body,
            ClassifierModel::Forest($m) => $body,
            ClassifierModel::Ferns($m) => $body,
        }
    };
}

impl ClassifierModel {
    /// The kind.
    pub fn kind(&self) -> ClassifierKind {
        match self {
            ClassifierModel::Svm(_) => ClassifierKind::Svm,
            ClassifierModel::Mlp(_) => ClassifierKind::Mlp,
            ClassifierModel::Knn(_) => ClassifierKind::Knn,
            ClassifierModel::Pnn(_) => ClassifierKind::Pnn,
            ClassifierModel::Gmm(_) => ClassifierKind::Gmm,
            ClassifierModel::Forest(_) => ClassifierKind::Forest,
            ClassifierModel::Ferns(_) => ClassifierKind::Ferns,
        }
    }

    /// Checks a deserialised model's state (shapes, finite numbers, indices).
    pub fn validate(&self) -> Result<(), ClassifierError> {
        each_model!(self, m => m.validate())
    }
}

impl PosteriorClassifier for ClassifierModel {
    fn n_classes(&self) -> usize {
        each_model!(self, m => m.n_classes())
    }

    fn dim(&self) -> usize {
        each_model!(self, m => m.dim())
    }

    fn scratch_len(&self) -> usize {
        each_model!(self, m => m.scratch_len())
    }

    fn posterior(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) -> ClassifierResult<()> {
        each_model!(self, m => m.posterior(x, scratch, out))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_parse_and_grids_have_the_documented_sizes() {
        for k in ClassifierKind::ALL {
            assert_eq!(k.name().parse::<ClassifierKind>().unwrap(), k);
            for g in [Grid::Default, Grid::Full] {
                let grid = k.grid(g);
                assert!(!grid.is_empty());
                for p in &grid {
                    assert_eq!(p.kind(), k);
                    p.validate().unwrap();
                }
            }
        }
        assert!("tree".parse::<ClassifierKind>().is_err());
        assert_eq!(ClassifierKind::Svm.grid(Grid::Full).len(), 512);
        assert_eq!(ClassifierKind::Svm.grid(Grid::Default).len(), 12);
        assert_eq!(ClassifierKind::Pnn.grid(Grid::Full).len(), 64);
        assert_eq!(ClassifierKind::Ferns.grid(Grid::Full).len(), 300);
        assert_eq!(ClassifierKind::Knn.grid(Grid::Full).len(), 32);
        assert_eq!(ClassifierKind::Forest.grid(Grid::Full).len(), 10);
    }

    #[test]
    fn linspace_matches_numpy() {
        let v = linspace_pow10(-4.0, 1.0, 32);
        assert_eq!(v.len(), 32);
        assert!((v[0] - 1e-4).abs() < 1e-18 && (v[31] - 10.0).abs() < 1e-12);
        assert_eq!(linspace_pow10(0.0, 1.0, 1), vec![1.0]);
        assert!(linspace_pow10(0.0, 1.0, 0).is_empty());
    }
}
