#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The univariate MCD against a brute-force minimum-variance search over all
//! contiguous windows of h sorted values (ALGORITHMS.md §7.2, §12), with the
//! running-sum screening exercised at offsets where naive sums cancel.

use proptest::prelude::*;
use terrain_cluster::{ClusterError, McdParams, McdSubset, UnivariateMcd};

/// (start, mean, variance) of the first minimum-variance window, two-pass.
fn brute(values: &[f64], h: usize) -> (usize, f64, f64) {
    let mut s = values.to_vec();
    s.sort_by(f64::total_cmp);
    let mut best = (0, 0.0, f64::INFINITY);
    for i in 0..=s.len() - h {
        let w = &s[i..i + h];
        let m = w.iter().sum::<f64>() / h as f64;
        let v = w.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / h as f64;
        if v < best.2 {
            best = (i, m, v);
        }
    }
    best
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn raw_estimate_is_the_brute_force_minimum(
        core in prop::collection::vec(-3.0f64..3.0, 4..160),
        outliers in prop::collection::vec(10.0f64..100.0, 0..20),
        offset in prop::sample::select(vec![0.0, 1e3, 1e7, -1e5]),
        scale in prop::sample::select(vec![1e-3, 1.0, 1e3]),
        fraction in prop::sample::select(vec![None, Some(0.75), Some(0.5)]),
    ) {
        let values: Vec<f64> = core.iter().chain(&outliers).map(|v| offset + scale * v).collect();
        let params = McdParams {
            subset: fraction.map_or(McdSubset::MaxBreakdown, McdSubset::Fraction),
            ..McdParams::default()
        };
        let h = params.h(values.len());
        let (start, mean, var) = brute(&values, h);
        match UnivariateMcd::fit(&values, &params) {
            Ok(m) => {
                prop_assert_eq!(m.h, h);
                prop_assert_eq!(m.start, start);
                prop_assert!((m.raw_variance - var).abs() <= 1e-12 * var);
                prop_assert!((m.raw_mean - mean).abs() <= 1e-12 * mean.abs().max(scale));
            }
            Err(ClusterError::DegenerateFeatures { .. }) => prop_assert!(var == 0.0 || h > values.len()),
            Err(ClusterError::TooFewWindows { .. }) => prop_assert!(h < 2),
            Err(e) => prop_assert!(false, "{}", e),
        }
    }
}

#[test]
fn ties_between_windows_go_to_the_lowest() {
    // Evenly spaced values: every window of h has the same variance.
    let v: Vec<f64> = (0..101).map(|i| i as f64 * 0.5).collect();
    let m = UnivariateMcd::fit(&v, &McdParams::default()).unwrap();
    let (start, _, var) = brute(&v, m.h);
    assert_eq!(m.start, start);
    assert_eq!(start, 0);
    assert!((m.raw_variance - var).abs() <= 1e-12 * var);
}
