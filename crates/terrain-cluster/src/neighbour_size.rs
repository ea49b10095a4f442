//! Neighbour-set size estimation S̄ (ALGORITHMS.md §6, dissertation §6.3.2).
//!
//! ```text
//! k-means (k known) → labels c_i, member means μ_j, covariances Σ_j (+ ridge)
//! thr = χ²_{d, 0.95}
//! for each i:  l = 0
//!     while both x_{i−l−1} and x_{i+l+1} exist in i's sequence and
//!           D²(x_{i−l−1}; c_i) ≤ thr and D²(x_{i+l+1}; c_i) ≤ thr:  l += 1
//!     S_i = 2·l
//! S̄ = 2·round(mean_i S_i / 2)
//! ```
//!
//! - D²(x; j) = (x − μ_j)ᵀ Σ_j⁻¹ (x − μ_j); neighbours are tested against
//!   **x_i's** cluster, not their own; x_i itself is not tested.
//! - E29: S = |V| = 2l, not l. A30: S counts both sides.
//! - A34: "mapped to the next multiple of 2" is read as the *nearest* even
//!   integer (halves round up), since a path with a change at every window must
//!   give S̄ = 0 (Table 6.3); [`EvenRounding::Ceil`] keeps the literal reading.
//! - A35: the sequence ends cap l; neighbours never cross a sequence boundary.
//! - A36: the k-means run is seeded (random init, seed 0 by default) or KKZ, so
//!   the estimate is reproducible.
//!
//! **The bound (issue 14, [`SizeBound::DwellAndLength`]).** The χ²
//! test accepts a neighbour of another class whenever the classes overlap,
//! so on overlapping features l runs past the terrain patch (on a drive with
//! patches of about 40 windows it gave S̄ = 31.6, and MRF-EM with S = 32 lost
//! 23 TPR points to its GMM start). S̄ is therefore capped by
//!
//! - the **dwell structure of the labels**: the same statistic with the test
//!   replaced by "the neighbour has i's label", S_i^dwell = 2·min(distance to
//!   either end of the label run holding i), averaged and rounded **down** to
//!   an even number (a cap must not exceed what the runs support). On labels
//!   that follow the patches exactly this is what a perfect test gives
//!   (≈ patch length / 2, rounded down); labels that fragment the patches
//!   make it smaller, never larger than the runs the labels show;
//! - **each recording's length**: a set of S neighbours fits inside a
//!   recording of L windows only if S ≤ L − 1, so S̄ is at most the largest
//!   even number ≤ L_max − 1 over the recordings (larger sets are never
//!   complete anywhere).
//!
//! [`NeighbourSize::unbounded`] keeps the estimate before the caps. The
//! library default is [`SizeBound::None`] (the dissertation's rule), because
//! the feature-selection wrappers of Ch. 8 depend on it: J_MI scores a
//! candidate column by its MI with the labels of its own clustering, and with
//! the bound a pure-noise column keeps short runs that track its own values,
//! so the forward wrapper picks noise (tests/selection.rs,
//! `forward_mi_wrapper_picks_the_two_structured_features`, fails with the
//! bound). The clustering pipelines (`terrain-cluster`, `terrain-lab
//! clustering`) use the bound by default; `docs/results/clustering.md`
//! reports both.

use rayon::prelude::*;
use terrain_dsp::Gaussian;

use crate::defaults;
use crate::error::{ClusterError, check_matrix, check_sequences, invalid};
use crate::mixture::GaussianMixture;
use crate::stats::chi2_quantile;
use terrain_math::kmeans::{KMeans, KMeansInit, KMeansParams};

/// How the mean S_i is mapped to an even S̄ (A34).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum EvenRounding {
    /// 2·round(mean/2), halves up (default, A34).
    #[default]
    Nearest,
    /// 2·⌈mean/2⌉, the literal "next multiple of 2".
    Ceil,
}

/// What S_i counts (E29).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum NeighbourCount {
    /// S_i = |V| = 2·l, both sides (E29, default).
    #[default]
    BothSides,
    /// S_i = l, the printed argmax_l.
    OneSide,
}

/// Whether S̄ is capped (module docs, "The bound").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum SizeBound {
    /// S̄ ≤ the labels' dwell statistic and ≤ L_max − 1 (the clustering
    /// pipelines' default).
    DwellAndLength,
    /// The χ² estimate as it is (§6.3.2; the library default).
    #[default]
    None,
}

impl SizeBound {
    /// The name used in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            SizeBound::DwellAndLength => "dwell",
            SizeBound::None => "none",
        }
    }
}

/// Parameters of [`NeighbourSize::estimate`]. Defaults: random k-means init with
/// seed 0, confidence 0.95, ridge 1e-6, nearest-even rounding (A34), S = 2l
/// (E29), no bound (the dissertation's estimate; module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourSizeParams {
    /// Number of clusters of the k-means run, ≥ 1.
    pub k: usize,
    /// Its init (A36: seeded random, or KKZ).
    pub kmeans_init: KMeansInit,
    /// Its seed.
    pub seed: u64,
    /// Confidence of the χ²_d test, 0 < c < 1.
    pub confidence: f64,
    /// Ridge on the member covariances, ≥ 0.
    pub ridge: f64,
    /// Mapping of the mean to an even size.
    pub rounding: EvenRounding,
    /// What S_i counts.
    pub count: NeighbourCount,
    /// The cap on S̄.
    pub bound: SizeBound,
}

impl NeighbourSizeParams {
    /// k clusters, every other field at its default.
    pub fn new(k: usize) -> Self {
        Self {
            k,
            kmeans_init: KMeansInit::Random,
            seed: defaults::SEED,
            confidence: defaults::NEIGHBOUR_SIZE_CONFIDENCE,
            ridge: defaults::RIDGE,
            rounding: EvenRounding::Nearest,
            count: NeighbourCount::BothSides,
            bound: SizeBound::None,
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        if self.k == 0 || u32::try_from(self.k).is_err() {
            return Err(invalid("k", self.k, "must be between 1 and u32::MAX"));
        }
        if !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(invalid("confidence", self.confidence, "must be in (0, 1)"));
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(invalid("ridge", self.ridge, "must be finite and ≥ 0"));
        }
        Ok(())
    }
}

/// The estimate and its ingredients.
#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourSize {
    /// S̄, even: the neighbour count to give [`MrfEmParams`](crate::MrfEmParams),
    /// after the bound.
    pub size: usize,
    /// S̄ before the bound (the dissertation's estimate).
    pub unbounded: usize,
    /// The dwell cap: the statistic with "has i's label" as the test, rounded
    /// down to even.
    pub dwell_bound: usize,
    /// The recording-length cap: the largest even number ≤ L_max − 1.
    pub length_bound: usize,
    /// mean_i S_i before rounding.
    pub mean: f64,
    /// S_i = 2·l_i per window.
    pub per_window: Vec<usize>,
    /// χ²_{d, confidence}.
    pub threshold: f64,
    /// The cluster labels the test used.
    pub labels: Vec<u32>,
}

impl NeighbourSize {
    /// Runs k-means and estimates S̄ on the row-major `n × d` matrix `x` of
    /// time-ordered sequences `sequence_lengths`.
    pub fn estimate(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &NeighbourSizeParams,
    ) -> Result<NeighbourSize, ClusterError> {
        params.validate()?;
        let km = KMeans::fit(
            x,
            d,
            &KMeansParams {
                seed: params.seed,
                ..KMeansParams::new(params.k).with_init(params.kmeans_init.clone())
            },
        )?;
        Self::from_labels(x, d, sequence_lengths, &km.labels, params)
    }

    /// Estimates S̄ from a given hard clustering (labels `0..params.k`); the
    /// k-means fields of `params` are ignored.
    pub fn from_labels(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        labels: &[u32],
        params: &NeighbourSizeParams,
    ) -> Result<NeighbourSize, ClusterError> {
        params.validate()?;
        let n = check_matrix(x, d)?;
        check_sequences(sequence_lengths, n)?;
        let model = GaussianMixture::from_labels(x, d, labels, params.k, params.ridge)?;
        let threshold = chi2_quantile(d, params.confidence)?;
        let mut bounds = Vec::with_capacity(n);
        let mut at = 0;
        for &l in sequence_lengths {
            bounds.extend(std::iter::repeat_n((at, at + l), l));
            at += l;
        }
        let comps = &model.components;
        let per_window: Vec<usize> = (0..n)
            .into_par_iter()
            .map_init(
                || vec![0.0; d],
                |scratch, i| {
                    let (a, b) = bounds[i];
                    let g = &comps[labels[i] as usize];
                    let inside = |r: usize, s: &mut [f64]| {
                        mahalanobis_sq(g, &x[r * d..(r + 1) * d], s) <= threshold
                    };
                    let mut l = 0;
                    while i > a + l
                        && i + l + 1 < b
                        && inside(i - l - 1, scratch)
                        && inside(i + l + 1, scratch)
                    {
                        l += 1;
                    }
                    match params.count {
                        NeighbourCount::BothSides => 2 * l,
                        NeighbourCount::OneSide => l,
                    }
                },
            )
            .collect();
        let mean = per_window.iter().sum::<usize>() as f64 / n as f64;
        let even = |m: f64| {
            let half = m / 2.0;
            2 * match params.rounding {
                EvenRounding::Nearest => half.round(),
                EvenRounding::Ceil => half.ceil(),
            } as usize
        };
        let unbounded = even(mean);
        // The dwell statistic: l_i = distance to the nearer end of i's label run.
        let mut dwell_sum = 0usize;
        let mut at = 0;
        for &len in sequence_lengths {
            let mut r = at;
            while r < at + len {
                let mut e = r + 1;
                while e < at + len && labels[e] == labels[r] {
                    e += 1;
                }
                for i in r..e {
                    let l = (i - r).min(e - 1 - i);
                    dwell_sum += match params.count {
                        NeighbourCount::BothSides => 2 * l,
                        NeighbourCount::OneSide => l,
                    };
                }
                r = e;
            }
            at += len;
        }
        // A cap rounds down: the largest even size the runs support.
        let dwell_bound = 2 * (dwell_sum as f64 / n as f64 / 2.0).floor() as usize;
        let longest = sequence_lengths.iter().copied().max().unwrap_or(1);
        let length_bound = (longest - 1) / 2 * 2;
        let size = match params.bound {
            SizeBound::DwellAndLength => unbounded.min(dwell_bound).min(length_bound),
            SizeBound::None => unbounded,
        };
        Ok(NeighbourSize {
            size,
            unbounded,
            dwell_bound,
            length_bound,
            mean,
            per_window,
            threshold,
            labels: labels.to_vec(),
        })
    }
}

/// (x − μ)ᵀ Σ⁻¹ (x − μ) through the Cholesky factor (forward substitution).
pub(crate) fn mahalanobis_sq(g: &Gaussian, x: &[f64], scratch: &mut [f64]) -> f64 {
    let d = g.dim();
    let mut m = 0.0;
    for i in 0..d {
        let s: f64 = g.chol[i * d..i * d + i]
            .iter()
            .zip(&scratch[..i])
            .map(|(l, z)| l * z)
            .sum();
        let z = (x[i] - g.mean[i] - s) / g.chol[i * d + i];
        scratch[i] = z;
        m += z * z;
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_math::CheckError;

    #[test]
    fn params_rules() {
        assert!(NeighbourSizeParams::new(3).validate().is_ok());
        let field = |p: NeighbourSizeParams| match p.validate() {
            Err(ClusterError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(NeighbourSizeParams::new(0)), "k");
        assert_eq!(
            field(NeighbourSizeParams {
                confidence: 1.0,
                ..NeighbourSizeParams::new(2)
            }),
            "confidence"
        );
        assert_eq!(
            field(NeighbourSizeParams {
                ridge: -1.0,
                ..NeighbourSizeParams::new(2)
            }),
            "ridge"
        );
    }

    #[test]
    fn mahalanobis_by_hand() {
        let g = Gaussian::new(vec![1.0, 2.0], &[4.0, 1.0, 1.0, 2.0], 0.0).unwrap();
        let x = [2.0, 0.0];
        // Σ⁻¹ = [2 −1; −1 4] / 7; dx = (1, −2): (2 + 4 + 16)/7 = 22/7.
        let mut s = [0.0; 2];
        assert!((mahalanobis_sq(&g, &x, &mut s) - 22.0 / 7.0).abs() < 1e-14);
    }

    #[test]
    fn dwell_runs_by_hand_and_rounding() {
        // 1-D, two well-separated classes in runs of 5: window i's l is the
        // distance to the nearer run end, capped by the run.
        let x: Vec<f64> = (0..20)
            .map(|i| if (i / 5) % 2 == 0 { 0.0 } else { 100.0 } + 0.01 * ((i * 7) % 5) as f64)
            .collect();
        let labels: Vec<u32> = (0..20).map(|i| ((i / 5) % 2) as u32).collect();
        let r = NeighbourSize::from_labels(&x, 1, &[20], &labels, &NeighbourSizeParams::new(2))
            .unwrap();
        let want: Vec<usize> = (0..20).map(|i| 2 * [0, 1, 2, 1, 0][i % 5]).collect();
        assert_eq!(r.per_window, want);
        assert!((r.mean - 1.6).abs() < 1e-15);
        assert_eq!(r.size, 2);
        // Runs of 3: S = [0, 2, 0], mean 2/3: nearest even 0, ceil 2.
        let labels3: Vec<u32> = (0..21).map(|i| ((i / 3) % 2) as u32).collect();
        let x3: Vec<f64> = labels3
            .iter()
            .enumerate()
            .map(|(i, &l)| 100.0 * f64::from(l) + 0.01 * (i % 3) as f64)
            .collect();
        let r3 = NeighbourSize::from_labels(&x3, 1, &[21], &labels3, &NeighbourSizeParams::new(2))
            .unwrap();
        assert!((r3.mean - 2.0 / 3.0).abs() < 1e-15);
        assert_eq!(r3.size, 0);
        let ceil = NeighbourSizeParams {
            rounding: EvenRounding::Ceil,
            ..NeighbourSizeParams::new(2)
        };
        assert_eq!(
            NeighbourSize::from_labels(&x3, 1, &[21], &labels3, &ceil)
                .unwrap()
                .size,
            2
        );
        let one = NeighbourSizeParams {
            count: NeighbourCount::OneSide,
            ..NeighbourSizeParams::new(2)
        };
        let r1 = NeighbourSize::from_labels(&x, 1, &[20], &labels, &one).unwrap();
        assert_eq!(
            r1.per_window,
            want.iter().map(|s| s / 2).collect::<Vec<_>>()
        );
        // Sequence ends cap l: cut the path after window 2.
        let r = NeighbourSize::from_labels(&x, 1, &[3, 17], &labels, &NeighbourSizeParams::new(2))
            .unwrap();
        assert_eq!(&r.per_window[..5], &[0, 2, 0, 0, 0]);
    }
}
