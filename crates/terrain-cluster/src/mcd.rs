//! Univariate minimum covariance determinant (Rousseeuw & Leroy 1987;
//! ALGORITHMS.md §7.2, dissertation §7.2.2).
//!
//! In one dimension the MCD h-subset is a contiguous window of the sorted
//! values: among all n − h + 1 windows of h sorted values, the one of minimum
//! variance (1/h) gives the raw location μ0 and scale σ0². Then, following
//! sklearn's `MinCovDet.correct_covariance` and `reweight_covariance`:
//!
//! - consistency: σ² = σ0² · median_i((w_i − μ0)²/σ0²) / χ²_{1,0.5} (np.median:
//!   the mean of the two middle values for even n);
//! - reweighting: keep the values with (w_i − μ0)²/σ² ≤ χ²_{1,0.975} and take
//!   their mean μ_w and variance σ_w² (ddof = 1).
//!
//! h defaults to ⌊(n + 2)/2⌋, the maximum-breakdown ⌊(n+p+1)/2⌋ with p = 1
//! (A40). sklearn's 1-D `fast_mcd` shortcut picks the shortest half instead of
//! the minimum-variance one and is not an oracle (§12); the tests compare with
//! a brute-force search.
//!
//! **Running sums.** Window variances come from prefix sums of the sorted
//! values (centred at the median) in double-double arithmetic, O(n) after the
//! sort; the best candidates (up to [`EXACT_CANDIDATES`] within a relative 1e-12
//! of the smallest) are recomputed exactly with two passes and the smallest
//! exact variance wins, ties to the lowest window.
//!
//! FAST-MCD (§7.3) is not implemented: the thesis's outlier step needs only the
//! univariate estimator.

use crate::defaults;
use crate::error::{ClusterError, invalid};
use crate::stats::chi2_quantile;
use terrain_math::CheckError;

/// Most near-minimal windows whose variance is recomputed exactly.
pub const EXACT_CANDIDATES: usize = 64;

/// Size h of the MCD subset.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub enum McdSubset {
    /// h = ⌊(n + 2)/2⌋, maximum breakdown (A40).
    #[default]
    MaxBreakdown,
    /// h = ⌈f·n⌉ for f ∈ [0.5, 1] (Rousseeuw suggests 0.75 for efficiency).
    Fraction(f64),
    /// This h, 2 ≤ h ≤ n.
    Count(usize),
}

/// Parameters of [`UnivariateMcd::fit`]. Defaults: maximum-breakdown h,
/// consistency correction on, reweighting quantile 0.975.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct McdParams {
    /// Subset size rule.
    pub subset: McdSubset,
    /// Apply the consistency correction (median / χ²_{1,0.5}).
    pub consistency: bool,
    /// Quantile q of χ²_1 for the reweighting step, 0 < q < 1.
    pub quantile: f64,
}

impl Default for McdParams {
    fn default() -> Self {
        Self {
            subset: McdSubset::MaxBreakdown,
            consistency: true,
            quantile: defaults::MCD_QUANTILE,
        }
    }
}

impl McdParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        match self.subset {
            McdSubset::Fraction(f) if !(0.5..=1.0).contains(&f) => {
                return Err(invalid("subset", f, "the fraction must be in [0.5, 1]"));
            }
            McdSubset::Count(h) if h < 2 => {
                return Err(invalid("subset", h, "h must be at least 2"));
            }
            _ => {}
        }
        if !(self.quantile > 0.0 && self.quantile < 1.0) {
            return Err(invalid("quantile", self.quantile, "must be in (0, 1)"));
        }
        Ok(())
    }

    /// h for n values.
    pub fn h(&self, n: usize) -> usize {
        match self.subset {
            McdSubset::MaxBreakdown => (n + 2) / 2,
            McdSubset::Fraction(f) => ((f * n as f64).ceil() as usize).clamp(1, n),
            McdSubset::Count(h) => h,
        }
    }
}

/// A fitted univariate MCD.
#[derive(Debug, Clone, PartialEq)]
pub struct UnivariateMcd {
    /// Subset size h.
    pub h: usize,
    /// Start of the minimum-variance window in the sorted values.
    pub start: usize,
    /// Raw location μ0: mean of the window.
    pub raw_mean: f64,
    /// Raw scale σ0²: variance (1/h) of the window.
    pub raw_variance: f64,
    /// σ0² after the consistency correction (σ0² itself if it is off).
    pub variance: f64,
    /// Reweighted location μ_w.
    pub mean: f64,
    /// Reweighted variance σ_w² (ddof = 1).
    pub reweighted_variance: f64,
    /// Values kept by the reweighting step.
    pub kept: usize,
    /// χ²_{1,q}, the reweighting (and outlier) threshold.
    pub threshold: f64,
}

impl UnivariateMcd {
    /// Fits the MCD of `values` (n ≥ 2, finite).
    ///
    /// Errors: bad parameters; n < 2 or h > n ([`ClusterError::TooFewWindows`]);
    /// a non-finite value; a zero-variance subset or reweighted set
    /// ([`ClusterError::DegenerateFeatures`]).
    pub fn fit(values: &[f64], params: &McdParams) -> Result<UnivariateMcd, ClusterError> {
        params.validate()?;
        let n = values.len();
        let h = params.h(n);
        if n < 2 || h > n || h < 2 {
            return Err(ClusterError::TooFewWindows {
                what: "the univariate MCD",
                got: n,
                needed: h.max(2),
                k: 1,
            });
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ClusterError::Check(CheckError::NonFinite {
                what: "MCD values",
                index: i,
                width: 1,
                value: values[i],
            }));
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let start = min_variance_window(&sorted, h);
        let (raw_mean, raw_variance) = mean_var(&sorted[start..start + h]);
        let degenerate = |got| ClusterError::DegenerateFeatures {
            what: "MCD h-subset (values of non-zero spread)",
            got,
            needed: 2,
        };
        if raw_variance <= 0.0 {
            return Err(degenerate(1));
        }
        let mut variance = raw_variance;
        if params.consistency {
            let mut dist: Vec<f64> = values
                .iter()
                .map(|w| (w - raw_mean) * (w - raw_mean) / raw_variance)
                .collect();
            dist.sort_by(f64::total_cmp);
            let med = if n % 2 == 1 {
                dist[n / 2]
            } else {
                0.5 * (dist[n / 2 - 1] + dist[n / 2])
            };
            variance = raw_variance * med / chi2_quantile(1, 0.5)?;
            if variance <= 0.0 {
                return Err(degenerate(1));
            }
        }
        let threshold = chi2_quantile(1, params.quantile)?;
        let kept: Vec<f64> = values
            .iter()
            .copied()
            .filter(|w| (w - raw_mean) * (w - raw_mean) / variance <= threshold)
            .collect();
        if kept.len() < 2 {
            return Err(degenerate(kept.len()));
        }
        let (mean, var_pop) = mean_var(&kept);
        let m = kept.len() as f64;
        let reweighted_variance = var_pop * m / (m - 1.0);
        if reweighted_variance <= 0.0 {
            return Err(degenerate(1));
        }
        Ok(UnivariateMcd {
            h,
            start,
            raw_mean,
            raw_variance,
            variance,
            mean,
            reweighted_variance,
            kept: kept.len(),
            threshold,
        })
    }

    /// (w − μ_w)² / σ_w², the squared standardised distance under the
    /// reweighted estimate.
    pub fn distance_sq(&self, w: f64) -> f64 {
        (w - self.mean) * (w - self.mean) / self.reweighted_variance
    }
}

/// Two-pass mean and variance (1/len).
fn mean_var(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64;
    (m, var)
}

/// Start of the minimum-variance window of h sorted values (module docs).
fn min_variance_window(sorted: &[f64], h: usize) -> usize {
    let n = sorted.len();
    let centre = sorted[n / 2];
    let mut s1 = Vec::with_capacity(n + 1);
    let mut s2 = Vec::with_capacity(n + 1);
    let (mut a, mut b) = (Dd::ZERO, Dd::ZERO);
    s1.push(a);
    s2.push(b);
    for &v in sorted {
        let y = v - centre;
        a = a.add(Dd::from(y));
        b = b.add(Dd::prod(y, y));
        s1.push(a);
        s2.push(b);
    }
    let hf = h as f64;
    let approx: Vec<f64> = (0..=n - h)
        .map(|i| {
            let m1 = s1[i + h].sub(s1[i]);
            let m2 = s2[i + h].sub(s2[i]);
            // (Σy² − (Σy)²/h) / h
            m2.sub(m1.mul(m1).div(hf)).hi / hf
        })
        .collect();
    let best = approx.iter().copied().fold(f64::INFINITY, f64::min);
    let slack = 1e-12 * best.abs() + f64::MIN_POSITIVE;
    let mut cands: Vec<usize> = (0..approx.len())
        .filter(|&i| approx[i] <= best + slack)
        .collect();
    cands.sort_by(|&x, &y| approx[x].total_cmp(&approx[y]).then(x.cmp(&y)));
    cands.truncate(EXACT_CANDIDATES);
    cands.sort_unstable();
    let mut start = cands[0];
    let mut start_var = f64::INFINITY;
    for &c in &cands {
        let v = mean_var(&sorted[c..c + h]).1;
        if v < start_var {
            start_var = v;
            start = c;
        }
    }
    start
}

/// A double-double number hi + lo (|lo| ≤ ulp(hi)/2), for the prefix sums.
#[derive(Debug, Clone, Copy)]
struct Dd {
    hi: f64,
    lo: f64,
}

impl Dd {
    const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };

    fn from(v: f64) -> Dd {
        Dd { hi: v, lo: 0.0 }
    }

    fn two_sum(a: f64, b: f64) -> Dd {
        let s = a + b;
        let bb = s - a;
        Dd {
            hi: s,
            lo: (a - (s - bb)) + (b - bb),
        }
    }

    fn quick(a: f64, b: f64) -> Dd {
        let s = a + b;
        Dd {
            hi: s,
            lo: b - (s - a),
        }
    }

    fn prod(a: f64, b: f64) -> Dd {
        let p = a * b;
        Dd {
            hi: p,
            lo: a.mul_add(b, -p),
        }
    }

    fn add(self, o: Dd) -> Dd {
        let s = Dd::two_sum(self.hi, o.hi);
        let t = Dd::two_sum(self.lo, o.lo);
        let r = Dd::quick(s.hi, s.lo + t.hi);
        Dd::quick(r.hi, r.lo + t.lo)
    }

    fn sub(self, o: Dd) -> Dd {
        self.add(Dd {
            hi: -o.hi,
            lo: -o.lo,
        })
    }

    fn mul(self, o: Dd) -> Dd {
        let p = Dd::prod(self.hi, o.hi);
        Dd::quick(p.hi, p.lo + (self.hi * o.lo + self.lo * o.hi))
    }

    fn div(self, b: f64) -> Dd {
        let q1 = self.hi / b;
        let p = Dd::prod(q1, b);
        let r = ((self.hi - p.hi) - p.lo) + self.lo;
        Dd::quick(q1, r / b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Brute force: every window, two-pass variance.
    fn brute(values: &[f64], h: usize) -> (usize, f64, f64) {
        let mut s = values.to_vec();
        s.sort_by(f64::total_cmp);
        let mut best = (0, f64::INFINITY, 0.0);
        for i in 0..=s.len() - h {
            let (m, v) = mean_var(&s[i..i + h]);
            if v < best.1 {
                best = (i, v, m);
            }
        }
        best
    }

    #[test]
    fn params_rules() {
        assert!(McdParams::default().validate().is_ok());
        let field = |p: McdParams| match p.validate() {
            Err(ClusterError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        let with = |subset| McdParams {
            subset,
            ..McdParams::default()
        };
        assert_eq!(field(with(McdSubset::Fraction(0.4))), "subset");
        assert_eq!(field(with(McdSubset::Count(1))), "subset");
        assert_eq!(
            field(McdParams {
                quantile: 1.0,
                ..McdParams::default()
            }),
            "quantile"
        );
        assert_eq!(McdParams::default().h(10), 6);
        assert_eq!(McdParams::default().h(11), 6);
        assert_eq!(with(McdSubset::Fraction(0.75)).h(10), 8);
    }

    #[test]
    fn matches_brute_force_far_from_zero() {
        // A large offset makes naive running sums cancel; the result must not care.
        for offset in [0.0, 1e6] {
            let v: Vec<f64> = (0..301)
                .map(|i| {
                    let t = i as f64;
                    offset + (t * 1.618).sin() * 3.0 + if i % 17 == 0 { 40.0 } else { 0.0 }
                })
                .collect();
            let m = UnivariateMcd::fit(&v, &McdParams::default()).unwrap();
            let (start, var, mean) = brute(&v, m.h);
            assert_eq!(m.start, start);
            assert!((m.raw_variance - var).abs() <= 1e-12 * var);
            assert!((m.raw_mean - mean).abs() <= 1e-12 * mean.abs().max(1.0));
        }
    }

    #[test]
    fn degenerate_and_short_inputs() {
        assert!(matches!(
            UnivariateMcd::fit(&[1.0], &McdParams::default()),
            Err(ClusterError::TooFewWindows { .. })
        ));
        assert!(matches!(
            UnivariateMcd::fit(&[1.0, 1.0, 1.0, 5.0], &McdParams::default()),
            Err(ClusterError::DegenerateFeatures { .. })
        ));
        assert!(matches!(
            UnivariateMcd::fit(&[1.0, f64::NAN, 2.0], &McdParams::default()),
            Err(ClusterError::Check(CheckError::NonFinite { index: 1, .. }))
        ));
    }
}
