//! The clustering pipeline that produces the labels every selection criterion
//! and the consensus index use (ALGORITHMS.md §8.1, dissertation §8.4.1):
//!
//! 1. z-score the feature subset (on the path being clustered, §1.7);
//! 2. remove k-NN/MCD outliers (§7.2) and
//! 3. initialise with PCA-MRF (S = 2) on the inliers (§7.1);
//! 4. GMM-EM on all rows;
//! 5. MRF-EM from the converged GMM with the estimated neighbour count S̄ (§6);
//! 6. labels a_i = argmax_j q_ij.
//!
//! Steps 2–3 are [`InitialModel`] with [`Init::PcaMrf`], so the pipeline is
//! deterministic except for the seeded k-means inside the neighbour-size
//! estimate.
//!
//! **Prepare once.** Steps 1–2 do not depend on k, and the k-NN outlier
//! weights are the costliest part of them, so they are split off:
//! [`PreparedFeatures::new`] z-scores and finds the outliers, and
//! [`ClusteringPipeline::run_prepared`] does the rest for any k (the k
//! estimators and the consensus run many k on one subset). The initial model
//! is then `InitialModel` on the inlier rows with the inlier counts per
//! sequence as sequences and no second outlier step, which is what
//! `InitialModel` does internally (PDDP works on X', A39 cuts the members'
//! subsequence at sequence changes); a test checks the two agree bit for bit.

use crate::{
    GmmEm, GmmEmParams, Init, InitParams, InitialModel, MrfEm, MrfEmParams, NeighbourSize,
    NeighbourSizeParams, OutlierParams, OutlierRemoval, defaults,
};
use terrain_dsp::ZScore;
use terrain_math::CheckError;

use super::error::{SelectionError, check_matrix, invalid};

/// Where the MRF's neighbour count comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum NeighbourChoice {
    /// S̄ of §6 on the clustered features (the thesis's pipeline).
    #[default]
    Estimated,
    /// A fixed even S (0 makes the last step plain GMM-EM, A33).
    Fixed(usize),
}

/// Parameters of [`ClusteringPipeline::run`]. Defaults: z-score on, PCA-MRF
/// init with the default outlier removal (k = 16), S̄ estimated, [`MrfEmParams::default`] (β = 0.5, Gaussian kernel,
/// ε = 1e-3, 500 iterations, ridge 1e-6; its `neighbours` is replaced by S̄),
/// seed 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PipelineParams {
    /// Number of clusters, ≥ 1.
    pub k: usize,
    /// z-score the features first (step 1).
    pub standardize: bool,
    /// The initialisation of steps 2–3.
    pub init: Init,
    /// Outlier removal before the PDDP inits (§7.2); `None` keeps every row.
    /// The random and k-means inits never remove outliers.
    pub outliers: Option<OutlierParams>,
    /// The MRF's neighbour count.
    pub neighbours: NeighbourChoice,
    /// EM settings of steps 4–5 (`max_iter`, `tol`, `ridge` for both; `beta`,
    /// `kernel`, `labels` for the MRF). `neighbours` is ignored.
    pub em: MrfEmParams,
    /// Seed of the k-means inside the neighbour-size estimate (and of the
    /// random inits, if chosen).
    pub seed: u64,
}

impl PipelineParams {
    /// k clusters, every other field at its default.
    pub fn new(k: usize) -> Self {
        Self {
            k,
            standardize: true,
            init: Init::PcaMrf,
            outliers: Some(OutlierParams::default()),
            neighbours: NeighbourChoice::Estimated,
            em: MrfEmParams::default(),
            seed: defaults::SEED,
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SelectionError> {
        if self.k == 0 || u32::try_from(self.k).is_err() {
            return Err(invalid("k", self.k, "must be between 1 and u32::MAX"));
        }
        if let NeighbourChoice::Fixed(s) = self.neighbours
            && !s.is_multiple_of(2)
        {
            return Err(invalid(
                "neighbours",
                s,
                "S counts both sides and must be even",
            ));
        }
        if let Some(o) = &self.outliers {
            o.validate()?;
        }
        self.em.validate()?;
        Ok(())
    }
}

/// Steps 1–2 of the pipeline for one feature subset: the clustered matrix and
/// its inliers. Independent of k.
#[derive(Debug, Clone, PartialEq)]
pub struct PreparedFeatures {
    /// The clustered matrix: the input, z-scored if `standardize`.
    pub x: Vec<f64>,
    /// Its dimension d.
    pub d: usize,
    /// The time-ordered sequence lengths (summing to n).
    pub sequences: Vec<usize>,
    /// The outlier step, if it ran.
    pub outliers: Option<OutlierRemoval>,
}

impl PreparedFeatures {
    /// z-scores the row-major `n × d` matrix `x` (if `params.standardize`) and
    /// removes outliers (if `params.outliers` and a PDDP init).
    pub fn new(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &PipelineParams,
    ) -> Result<PreparedFeatures, SelectionError> {
        Self::new_with(x, d, sequence_lengths, params, |z, d, o| {
            Ok(OutlierRemoval::fit(z, d, o)?)
        })
    }

    /// [`new`](Self::new) with the outlier step delegated to `outliers`,
    /// which receives the z-scored matrix, d and the outlier parameters and
    /// must return what [`OutlierRemoval::fit`] returns for them (the
    /// consensus caches it per feature subset across candidate k).
    pub(crate) fn new_with(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &PipelineParams,
        outliers: impl FnOnce(&[f64], usize, &OutlierParams) -> Result<OutlierRemoval, SelectionError>,
    ) -> Result<PreparedFeatures, SelectionError> {
        params.validate()?;
        let n = check_matrix("feature matrix", x, d)?;
        if n < 2 {
            return Err(SelectionError::Check(CheckError::TooFewRows {
                what: "clustering pipeline",
                got: n,
                needed: 2,
            }));
        }
        let total: usize = sequence_lengths.iter().sum();
        if total != n || sequence_lengths.contains(&0) {
            return Err(SelectionError::Check(CheckError::Length {
                what: "sequence lengths (sum, each ≥ 1)",
                got: total,
                expected: n,
            }));
        }
        let mut z = x.to_vec();
        if params.standardize {
            ZScore::fit(x, d)?.transform(&mut z)?;
        }
        let outliers = match (&params.outliers, params.init.refinement()) {
            (Some(o), Some(_)) => Some(outliers(&z, d, o)?),
            _ => None,
        };
        Ok(PreparedFeatures {
            x: z,
            d,
            sequences: sequence_lengths.to_vec(),
            outliers,
        })
    }

    /// Number of rows n.
    pub fn rows(&self) -> usize {
        self.x.len() / self.d
    }

    /// The initial model of steps 2–3 for k components: `init` on the inlier
    /// rows (PDDP variants) or on all rows (random, k-means).
    pub fn initial_model(
        &self,
        k: usize,
        init: Init,
        seed: u64,
        em: MrfEmParams,
    ) -> Result<InitialModel, SelectionError> {
        let params = InitParams {
            seed,
            outliers: None,
            em: MrfEmParams {
                neighbours: crate::defaults::PCA_MRF_NEIGHBOURS,
                ..em
            },
            ..InitParams::new(k, init)
        };
        let Some(o) = self
            .outliers
            .as_ref()
            .filter(|_| init.refinement().is_some())
        else {
            return Ok(InitialModel::fit(
                &self.x,
                self.d,
                &self.sequences,
                &params,
            )?);
        };
        let inliers = o.inliers();
        let d = self.d;
        let mut xs = Vec::with_capacity(inliers.len() * d);
        for &i in &inliers {
            xs.extend_from_slice(&self.x[i * d..(i + 1) * d]);
        }
        // Inlier counts per sequence; a sequence without inliers disappears.
        let mut lens = Vec::with_capacity(self.sequences.len());
        let mut start = 0;
        for &len in &self.sequences {
            let count = o.outliers[start..start + len]
                .iter()
                .filter(|&&b| !b)
                .count();
            if count > 0 {
                lens.push(count);
            }
            start += len;
        }
        if inliers.is_empty() {
            return Err(SelectionError::Check(CheckError::TooFewRows {
                what: "initial model (inliers)",
                got: 0,
                needed: k,
            }));
        }
        Ok(InitialModel::fit(&xs, d, &lens, &params)?)
    }
}

/// One run of the pipeline and everything the criteria need.
#[derive(Debug, Clone, PartialEq)]
pub struct ClusteringPipeline {
    /// The clustered matrix: the input, z-scored if `standardize`.
    pub x: Vec<f64>,
    /// Its dimension d.
    pub d: usize,
    /// The GMM of step 4.
    pub gmm: GmmEm,
    /// The neighbour count S used by the MRF.
    pub neighbours: usize,
    /// The MRF of step 5.
    pub mrf: MrfEm,
    /// Labels, argmax q (or what `em.labels` says).
    pub labels: Vec<u32>,
}

impl ClusteringPipeline {
    /// Runs the pipeline on the row-major `n × d` matrix `x` whose rows are the
    /// time-ordered sequences of `sequence_lengths`.
    pub fn run(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &PipelineParams,
    ) -> Result<ClusteringPipeline, SelectionError> {
        let prepared = PreparedFeatures::new(x, d, sequence_lengths, params)?;
        Self::run_prepared(&prepared, params)
    }

    /// Steps 3–6 on prepared features (which must have been prepared with the
    /// same `standardize`, `outliers` and `init`).
    pub fn run_prepared(
        prepared: &PreparedFeatures,
        params: &PipelineParams,
    ) -> Result<ClusteringPipeline, SelectionError> {
        params.validate()?;
        let (z, d, seqs) = (&prepared.x, prepared.d, &prepared.sequences[..]);
        let k = params.k;
        let init = prepared.initial_model(k, params.init, params.seed, params.em)?;
        let gmm_params = GmmEmParams {
            max_iter: params.em.max_iter,
            tol: params.em.tol,
            ridge: params.em.ridge,
            ..GmmEmParams::from_model(init.model)
        };
        let gmm = GmmEm::fit(z, d, &gmm_params)?;
        let neighbours = match params.neighbours {
            NeighbourChoice::Fixed(s) => s,
            NeighbourChoice::Estimated => {
                let p = NeighbourSizeParams {
                    seed: params.seed,
                    ridge: params.em.ridge,
                    ..NeighbourSizeParams::new(k)
                };
                NeighbourSize::estimate(z, d, seqs, &p)?.size
            }
        };
        let mrf_params = MrfEmParams {
            neighbours,
            ..params.em
        };
        let mrf = MrfEm::fit(z, d, seqs, &gmm.model, &mrf_params)?;
        Ok(ClusteringPipeline {
            labels: mrf.labels.clone(),
            x: z.clone(),
            d,
            gmm,
            neighbours,
            mrf,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn blobs(n: usize) -> Vec<f64> {
        (0..n)
            .flat_map(|i| {
                let c = ((i / 20) % 3) as f64;
                let t = i as f64;
                [4.0 * c + (t * 1.37).sin(), -3.0 * c + (t * 2.11).cos()]
            })
            .collect()
    }

    #[test]
    fn params_rules() {
        assert!(PipelineParams::new(3).validate().is_ok());
        let field = |p: PipelineParams| match p.validate() {
            Err(SelectionError::Check(CheckError::InvalidParam { field, .. })) => field,
            Err(SelectionError::Cluster(crate::ClusterError::Check(
                CheckError::InvalidParam { field, .. },
            ))) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(PipelineParams::new(0)), "k");
        assert_eq!(
            field(PipelineParams {
                neighbours: NeighbourChoice::Fixed(3),
                ..PipelineParams::new(2)
            }),
            "neighbours"
        );
        let mut p = PipelineParams::new(2);
        p.em.beta = -1.0;
        assert_eq!(field(p), "beta");
        let mut p = PipelineParams::new(2);
        p.outliers = Some(OutlierParams {
            knn: 0,
            ..OutlierParams::default()
        });
        assert_eq!(field(p), "knn");
    }

    #[test]
    fn recovers_three_runs() {
        let x = blobs(180);
        let r = ClusteringPipeline::run(&x, 2, &[180], &PipelineParams::new(3)).unwrap();
        assert_eq!(r.labels.len(), 180);
        // Every run of 20 windows gets one label, and the three terrains differ.
        for run in r.labels.chunks(20) {
            assert!(run.iter().all(|&l| l == run[0]));
        }
        assert_ne!(r.labels[0], r.labels[20]);
        assert_ne!(r.labels[20], r.labels[40]);
        assert_ne!(r.labels[0], r.labels[40]);
        assert!(r.neighbours > 0);
        let again = ClusteringPipeline::run(&x, 2, &[180], &PipelineParams::new(3)).unwrap();
        assert_eq!(r, again);
    }

    /// The prepared path equals `InitialModel` with its own outlier step, bit
    /// for bit, also across sequence boundaries.
    #[test]
    fn prepared_init_equals_the_internal_outlier_step() {
        let mut x = blobs(200);
        // Two far outliers, one in each sequence.
        x[2 * 10] = 40.0;
        x[2 * 150 + 1] = -35.0;
        let seqs = [120, 80];
        let p = PipelineParams::new(3);
        let prep = PreparedFeatures::new(&x, 2, &seqs, &p).unwrap();
        assert!(prep.outliers.as_ref().unwrap().count() >= 2);
        let ours = prep.initial_model(3, Init::PcaMrf, 0, p.em).unwrap();
        let theirs =
            InitialModel::fit(&prep.x, 2, &seqs, &InitParams::new(3, Init::PcaMrf)).unwrap();
        assert_eq!(ours.model, theirs.model);
        let run = ClusteringPipeline::run(&x, 2, &seqs, &p).unwrap();
        assert_eq!(run, ClusteringPipeline::run_prepared(&prep, &p).unwrap());
    }

    #[test]
    fn data_errors() {
        assert!(ClusteringPipeline::run(&[1.0], 1, &[1], &PipelineParams::new(1)).is_err());
        assert!(
            ClusteringPipeline::run(&[1.0, f64::NAN], 1, &[2], &PipelineParams::new(1)).is_err()
        );
        let x = blobs(60);
        assert!(ClusteringPipeline::run(&x, 2, &[50], &PipelineParams::new(2)).is_err());
    }
}
