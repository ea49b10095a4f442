//! Exact k-nearest-neighbour classifier (ALGORITHMS.md §2.3, dissertation
//! §5.2.1): Euclidean distance, `p(c = j | x) = n_j / k` with `n_j` the number of
//! the k nearest training rows in class j, distance ties broken by training
//! index (the lower index is nearer).
//!
//! The search is [`terrain_math::ExactKnn`]: exact, equal to brute force bit for
//! bit (ties included), no allocation per query, with a k-d tree, a
//! principal-axis walk and a scan to choose from ([`KnnSearch`]; the crate docs
//! of `terrain_math::knn` give the measured trade-off and why not `kiddo`).

use serde::{Deserialize, Serialize};
use terrain_math::ExactKnn;

pub use terrain_math::knn::{KD_TREE_MAX_DIM, KnnSearch};

use crate::classifier::{
    ClassifierResult, Fit, PosteriorClassifier, TrainingSet, check_input, check_labels, check_row,
    check_shape,
};
use crate::error::{ClassifierError, check_at_most, check_finite, check_len, invalid};

/// Hyper-parameters of the k-NN classifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct KnnParams {
    /// Number of neighbours k (default 5; the dissertation's grid is 1..=32, see
    /// [`KnnParams::grid`]). At least 1 and at most the number of training rows.
    pub k: usize,
    /// The exact search used (default [`KnnSearch::Auto`]).
    pub search: KnnSearch,
}

impl Default for KnnParams {
    fn default() -> Self {
        KnnParams {
            k: 5,
            search: KnnSearch::Auto,
        }
    }
}

impl KnnParams {
    /// The §5.4.1 grid: k = 1..=32, default search.
    pub fn grid() -> Vec<KnnParams> {
        (1..=32)
            .map(|k| KnnParams {
                k,
                ..KnnParams::default()
            })
            .collect()
    }

    /// Checks every field; the error names the first bad one. (`k` ≤ n is
    /// checked by [`Fit::fit`], which knows n.)
    pub fn validate(&self) -> ClassifierResult<()> {
        if self.k == 0 {
            return Err(invalid("k", self.k, "at least 1 neighbour"));
        }
        if self.k > u32::MAX as usize {
            return Err(invalid("k", self.k, "at most 2³² − 1 neighbours"));
        }
        Ok(())
    }
}

/// The serialised form of a fitted k-NN classifier: the training rows in their
/// original order (the search structure is rebuilt on load, deterministically).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KnnModel {
    /// The parameters it was fitted with.
    pub params: KnnParams,
    /// Number of classes.
    pub n_classes: usize,
    /// Feature dimension d.
    pub dim: usize,
    /// Training features, row-major `n × d`.
    pub x: Vec<f64>,
    /// Training labels, `< n_classes`.
    pub y: Vec<u32>,
}

impl KnnModel {
    /// Checks a deserialised model: valid parameters, d ≥ 1, at least 2 classes,
    /// consistent shapes, finite features, labels below `n_classes`, k ≤ n.
    pub fn validate(&self) -> ClassifierResult<()> {
        self.params.validate()?;
        check_shape(self.dim, self.n_classes)?;
        check_len("training features", self.x.len(), self.y.len() * self.dim)?;
        check_finite("training features", &self.x, self.dim)?;
        check_labels(&self.y, self.n_classes)?;
        if self.params.k > self.y.len() {
            return Err(invalid(
                "k",
                self.params.k,
                "must not exceed the number of training rows",
            ));
        }
        check_at_most("training rows", self.y.len(), u32::MAX as usize)?;
        Ok(())
    }
}

/// A fitted exact k-NN classifier. Serialises as a [`KnnModel`];
/// deserialising validates and rebuilds the search structure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "KnnModel", into = "KnnModel")]
pub struct KnnClassifier {
    params: KnnParams,
    n_classes: usize,
    /// The training rows, indexed (`params.search` resolved for d).
    knn: ExactKnn,
    /// Label of each row in the index's stored order.
    labels: Vec<u32>,
}

impl KnnClassifier {
    /// Builds the search structure over validated training rows. Deterministic.
    fn build(model: KnnModel) -> ClassifierResult<Self> {
        model.validate()?;
        let KnnModel {
            params,
            n_classes,
            dim: d,
            x,
            y,
        } = model;
        let knn = ExactKnn::new(&x, d, params.search)?;
        let labels = knn.order().iter().map(|&i| y[i as usize]).collect();
        Ok(KnnClassifier {
            params,
            n_classes,
            knn,
            labels,
        })
    }

    /// The parameters it was fitted with.
    pub fn params(&self) -> &KnnParams {
        &self.params
    }

    /// The search in use (`params().search` resolved for d, never `Auto`).
    pub fn search(&self) -> KnnSearch {
        self.knn.search()
    }

    /// Number of training rows.
    pub fn n_train(&self) -> usize {
        self.labels.len()
    }

    /// Checks the fitted state (shapes, finite features, labels); a model built by
    /// [`Fit::fit`] or deserialised is always valid.
    pub fn validate(&self) -> ClassifierResult<()> {
        KnnModel::from(self.clone()).validate()
    }

    /// The training indices of the k nearest rows of `x`, nearest first (ties by
    /// index), written into `neighbours` (length k); `scratch` as for
    /// [`PosteriorClassifier::posterior`]. No allocation.
    pub fn neighbours(
        &self,
        x: &[f64],
        scratch: &mut [f64],
        neighbours: &mut [usize],
    ) -> ClassifierResult<()> {
        let k = self.params.k;
        check_len("neighbour output", neighbours.len(), k)?;
        check_row(self, x, scratch)?;
        self.knn.nearest_unchecked(x, k, scratch);
        let order = self.knn.order();
        for (o, p) in neighbours.iter_mut().zip(&scratch[k..2 * k]) {
            *o = order[*p as usize] as usize;
        }
        Ok(())
    }
}

impl TryFrom<KnnModel> for KnnClassifier {
    type Error = ClassifierError;

    fn try_from(model: KnnModel) -> ClassifierResult<Self> {
        KnnClassifier::build(model)
    }
}

impl From<KnnClassifier> for KnnModel {
    fn from(c: KnnClassifier) -> KnnModel {
        let n = c.labels.len();
        let d = c.knn.dim();
        let points = c.knn.points();
        let mut x = vec![0.0; n * d];
        let mut y = vec![0; n];
        for (p, &i) in c.knn.order().iter().enumerate() {
            let i = i as usize;
            x[i * d..(i + 1) * d].copy_from_slice(&points[p * d..(p + 1) * d]);
            y[i] = c.labels[p];
        }
        KnnModel {
            params: c.params,
            n_classes: c.n_classes,
            dim: d,
            x,
            y,
        }
    }
}

impl Fit for KnnClassifier {
    type Params = KnnParams;

    /// Deterministic: the seed is ignored.
    fn fit(data: &TrainingSet<'_>, params: &KnnParams, _seed: u64) -> ClassifierResult<Self> {
        KnnClassifier::build(KnnModel {
            params: *params,
            n_classes: data.n_classes(),
            dim: data.dim(),
            x: data.x().to_vec(),
            y: data.y().to_vec(),
        })
    }
}

impl PosteriorClassifier for KnnClassifier {
    fn n_classes(&self) -> usize {
        self.n_classes
    }

    fn dim(&self) -> usize {
        self.knn.dim()
    }

    /// k distances, k positions, the centred and the rotated query.
    fn scratch_len(&self) -> usize {
        self.knn.scratch_len(self.params.k)
    }

    fn posterior(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) -> ClassifierResult<()> {
        check_input(self, x, scratch, out)?;
        let k = self.params.k;
        self.knn.nearest_unchecked(x, k, scratch);
        out.fill(0.0);
        for p in &scratch[k..2 * k] {
            out[self.labels[*p as usize] as usize] += 1.0;
        }
        // n_j / k, divided rather than multiplied by 1/k so that it is the
        // closed form bit for bit.
        let kf = k as f64;
        out.iter_mut().for_each(|o| *o /= kf);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    use super::*;
    use terrain_math::CheckError;

    /// Brute force: sort all rows by (distance², index).
    fn naive(x: &[f64], d: usize, q: &[f64], k: usize) -> Vec<usize> {
        let n = x.len() / d;
        let mut v: Vec<(f64, usize)> = (0..n)
            .map(|i| {
                let mut s = 0.0;
                for j in 0..d {
                    let t = x[i * d + j] - q[j];
                    s += t * t;
                }
                (s, i)
            })
            .collect();
        v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        v.iter().take(k).map(|p| p.1).collect()
    }

    /// Both searches against brute force: neighbours and posteriors bit for bit.
    fn check_against_naive(x: &[f64], d: usize, y: &[u32], queries: &[f64], k: usize) {
        let g = vec![0; y.len()];
        let t = TrainingSet::new(x, d, y, &g, 3).unwrap();
        for search in [
            KnnSearch::Auto,
            KnnSearch::PrincipalAxes,
            KnnSearch::Scan,
            KnnSearch::KdTree,
        ] {
            let m = KnnClassifier::fit(&t, &KnnParams { k, search }, 0).unwrap();
            let mut s = vec![0.0; m.scratch_len()];
            let mut nb = vec![0; k];
            let mut p = [0.0; 3];
            for q in queries.chunks(d) {
                m.neighbours(q, &mut s, &mut nb).unwrap();
                let want = naive(x, d, q, k);
                assert_eq!(nb, want, "{search:?}, query {q:?}");
                m.posterior(q, &mut s, &mut p).unwrap();
                let mut counts = [0.0; 3];
                for &i in &want {
                    counts[y[i] as usize] += 1.0;
                }
                for (a, c) in p.iter().zip(counts) {
                    assert_eq!(*a, c / k as f64);
                }
            }
        }
    }

    #[test]
    fn params_are_validated() {
        assert!(KnnParams::default().validate().is_ok());
        assert_eq!(KnnParams::grid().len(), 32);
        let e = KnnParams {
            k: 0,
            ..KnnParams::default()
        }
        .validate()
        .unwrap_err();
        assert!(matches!(
            e,
            ClassifierError::Check(CheckError::InvalidParam { field: "k", .. })
        ));
        let x = [0.0, 1.0];
        let t = TrainingSet::new(&x, 1, &[0, 1], &[0, 0], 2).unwrap();
        let e = KnnClassifier::fit(
            &t,
            &KnnParams {
                k: 3,
                ..KnnParams::default()
            },
            0,
        )
        .unwrap_err();
        assert!(matches!(
            e,
            ClassifierError::Check(CheckError::InvalidParam { field: "k", .. })
        ));
    }

    #[test]
    fn search_equals_brute_force_on_random_data() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for &(n, d, k) in &[
            (500, 3, 7),
            (300, 8, 1),
            (257, 5, 32),
            (40, 2, 40),
            (200, 1, 3),
        ] {
            let x: Vec<f64> = (0..n * d)
                .map(|_| rng.random::<f64>() * 2.0 - 1.0)
                .collect();
            let y: Vec<u32> = (0..n).map(|i| (i % 3) as u32).collect();
            let q: Vec<f64> = (0..50 * d)
                .map(|_| rng.random::<f64>() * 3.0 - 1.5)
                .collect();
            check_against_naive(&x, d, &y, &q, k);
        }
    }

    #[test]
    fn ties_go_to_the_lower_training_index() {
        // A coarse integer grid with many duplicates: almost every distance ties.
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (n, d) = (400, 3);
        let x: Vec<f64> = (0..n * d).map(|_| rng.random_range(0..4) as f64).collect();
        let y: Vec<u32> = (0..n).map(|_| rng.random_range(0..3)).collect();
        let q: Vec<f64> = (0..60 * d)
            .map(|_| rng.random_range(0..8) as f64 * 0.5)
            .collect();
        for k in [1, 2, 5, 16, 31] {
            check_against_naive(&x, d, &y, &q, k);
        }
        // Anisotropic, correlated data far from the origin: the rotation matters
        // and so does the skip margin.
        let x: Vec<f64> = (0..n)
            .flat_map(|_| {
                let a = rng.random_range(-3..4) as f64;
                let b = rng.random_range(-1..2) as f64;
                [1e3 + 10.0 * a, 1e3 + 10.0 * a + b, -5.0 + 0.1 * b]
            })
            .collect();
        let q: Vec<f64> = (0..60)
            .flat_map(|_| {
                let a = rng.random_range(-4..5) as f64;
                [1e3 + 10.0 * a, 1e3 + 10.0 * a, -5.0]
            })
            .collect();
        for k in [1, 3, 17] {
            check_against_naive(&x, d, &y, &q, k);
        }
        // All rows identical: the lowest indices win.
        let x = vec![1.0; 30];
        let y: Vec<u32> = (0..30).map(|i| (i % 3) as u32).collect();
        check_against_naive(&x, 1, &y, &[1.0, 0.0], 4);
    }

    #[test]
    fn posterior_input_is_checked_and_models_round_trip() {
        let x = [0.0, 0.0, 1.0, 1.0, 2.0, 2.0, 3.0, 3.0];
        let y = [0, 1, 1, 0];
        let t = TrainingSet::new(&x, 2, &y, &[0; 4], 2).unwrap();
        let m = KnnClassifier::fit(
            &t,
            &KnnParams {
                k: 3,
                ..KnnParams::default()
            },
            0,
        )
        .unwrap();
        m.validate().unwrap();
        let mut s = vec![0.0; m.scratch_len()];
        let mut p = [0.0; 2];
        m.posterior(&[0.9, 1.2], &mut s, &mut p).unwrap();
        assert_eq!(p, [1.0 / 3.0, 2.0 / 3.0]);
        assert!(matches!(
            m.posterior(&[0.0, f64::INFINITY], &mut s, &mut p),
            Err(ClassifierError::Check(CheckError::NonFinite {
                index: 1,
                ..
            }))
        ));
        assert!(m.posterior(&[0.0, 0.0], &mut s[..2], &mut p).is_err());
        assert!(m.posterior(&[0.0, 0.0], &mut s, &mut [0.0; 3]).is_err());
        let json = serde_json::to_string(&m).unwrap();
        let back: KnnClassifier = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m);
        let model: KnnModel = serde_json::from_str(&json).unwrap();
        assert_eq!(model.x, x);
        for bad in [
            json.replace("\"k\":3", "\"k\":9"),
            json.replace("\"n_classes\":2", "\"n_classes\":1"),
            json.replace("\"y\":[0,1,1,0]", "\"y\":[0,1,1,2]"),
            json.replace("\"y\":[0,1,1,0]", "\"y\":[0,1,1]"),
            json.replace("\"dim\":2", "\"dim\":0"),
        ] {
            assert_ne!(bad, json);
            assert!(
                serde_json::from_str::<KnnClassifier>(&bad).is_err(),
                "{bad}"
            );
        }
    }
}
