#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Neighbour-set size S̄ on synthetic paths with known dwell times (§6).
//!
//! The classes are 50 apart and the windows lie on two rings, of radius 0.5
//! and of radius 1, around their class centre: the per-axis variance is about
//! 0.3125, so every member's D² is at most about 3.2 < χ²_{2,0.95} = 5.99 and
//! every other class's is huge; the test is decided by the path alone. Then
//! window p of a patch of length L (away from the sequence ends) has
//! S = 2·min(p, L − 1 − p), and S̄ is the nearest even integer to their mean.

use terrain_cluster::{
    EvenRounding, KMeansInit, NeighbourSize, NeighbourSizeParams, chi2_quantile,
};

/// Path of `n` windows in patches of `dwell`, cycling through 3 classes 50 apart;
/// points on rings of radius 0.5 and 1 around the class centre.
fn path(n: usize, dwell: usize) -> (Vec<f64>, Vec<u32>) {
    let centres = [[0.0, 0.0], [50.0, 0.0], [0.0, 50.0]];
    let mut x = Vec::with_capacity(2 * n);
    let mut labels = Vec::with_capacity(n);
    for i in 0..n {
        let c = (i / dwell) % 3;
        let a = i as f64 * 2.399_963; // golden angle: no two points coincide
        let r = if i % 2 == 0 { 0.5 } else { 1.0 };
        x.extend([centres[c][0] + r * a.cos(), centres[c][1] + r * a.sin()]);
        labels.push(c as u32);
    }
    (x, labels)
}

/// Expected S_i by the dwell formula, capped at the sequence ends.
fn expected(n: usize, dwell: usize, lengths: &[usize]) -> Vec<usize> {
    let mut out = Vec::with_capacity(n);
    let mut start = 0;
    for &len in lengths {
        for i in start..start + len {
            let p = i % dwell;
            let patch = p.min(dwell - 1 - p);
            let ends = (i - start).min(start + len - 1 - i);
            out.push(2 * patch.min(ends));
        }
        start += len;
    }
    out
}

#[test]
fn known_dwell_times_give_the_dwell_formula() {
    // Dwell times 2 … 41 windows; several sequences that cut patches.
    for dwell in [2usize, 3, 5, 8, 13, 21, 41] {
        let n = 30 * dwell;
        let lengths = [n / 3, n - n / 3];
        let (x, labels) = path(n, dwell);
        let mut cut = lengths.to_vec();
        // Cut the first sequence inside a patch, so the end cap matters.
        if dwell > 2 {
            cut = vec![dwell + dwell / 2, n / 3 - dwell - dwell / 2, n - n / 3];
        }
        let want = expected(n, dwell, &cut);
        let r =
            NeighbourSize::from_labels(&x, 2, &cut, &labels, &NeighbourSizeParams::new(3)).unwrap();
        assert_eq!(r.per_window, want, "dwell {dwell}");
        let mean = want.iter().sum::<usize>() as f64 / n as f64;
        assert!((r.mean - mean).abs() < 1e-12);
        assert_eq!(r.size, 2 * (mean / 2.0).round() as usize, "dwell {dwell}");
        // The same through k-means (the classes are trivially separable).
        for init in [KMeansInit::Kkz, KMeansInit::Random] {
            let params = NeighbourSizeParams {
                kmeans_init: init,
                ..NeighbourSizeParams::new(3)
            };
            let e = NeighbourSize::estimate(&x, 2, &cut, &params).unwrap();
            assert_eq!(e.per_window, want, "dwell {dwell}, k-means");
            assert_eq!(e.size, r.size);
        }
    }
}

#[test]
fn a_change_at_every_window_gives_zero() {
    let (x, labels) = path(300, 1);
    let r =
        NeighbourSize::from_labels(&x, 2, &[300], &labels, &NeighbourSizeParams::new(3)).unwrap();
    assert!(r.per_window.iter().all(|&s| s == 0));
    assert_eq!((r.size, r.mean), (0, 0.0));
    let e = NeighbourSize::estimate(&x, 2, &[100, 200], &NeighbourSizeParams::new(3)).unwrap();
    assert_eq!(e.size, 0);
    // Noisy and overlapping, still alternating at every window: S̄ = 0 (Table 6.3, dist 0).
    let noisy: Vec<f64> = (0..400)
        .flat_map(|i| {
            let c = (i % 2) as f64 * 4.0;
            let t = i as f64;
            [c + (t * 12.9898).sin() * 1.3, (t * 78.233).cos() * 1.3]
        })
        .collect();
    let e = NeighbourSize::estimate(&noisy, 2, &[400], &NeighbourSizeParams::new(2)).unwrap();
    assert_eq!(e.size, 0, "mean {}", e.mean);
}

#[test]
fn longer_dwell_gives_larger_sizes_and_ceil_rounds_up() {
    let mut last = 0;
    for dwell in [1usize, 4, 10, 30] {
        let (x, labels) = path(600, dwell);
        let r = NeighbourSize::from_labels(&x, 2, &[600], &labels, &NeighbourSizeParams::new(3))
            .unwrap();
        assert!(r.size >= last, "dwell {dwell}: {} < {last}", r.size);
        last = r.size;
        let ceil = NeighbourSizeParams {
            rounding: EvenRounding::Ceil,
            ..NeighbourSizeParams::new(3)
        };
        let c = NeighbourSize::from_labels(&x, 2, &[600], &labels, &ceil).unwrap();
        assert_eq!(c.size, 2 * (r.mean / 2.0).ceil() as usize);
        assert!(c.size >= r.size);
    }
    assert!(last >= 10);
    // χ²_{6,0.95} = 12.5916 is the threshold for six features (ALGORITHMS.md §6).
    assert!((chi2_quantile(6, 0.95).unwrap() - 12.5916).abs() < 1e-4);
}
