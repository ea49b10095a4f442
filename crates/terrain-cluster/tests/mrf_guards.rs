//! MRF-EM's guards and the S̄ bound (issue 14): tests that fail when the
//! method regresses, on synthetic drives whose answer is known.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use terrain_cluster::{
    GmmEm, GmmEmParams, GmmInit, KMeansInit, MrfEm, MrfEmParams, MrfStop, NeighbourSize,
    NeighbourSizeParams, SizeBound, VanishRule,
};

/// Standard normal draws from a seeded xorshift (Box–Muller).
struct Normal(u64);

impl Normal {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }
    fn next(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Fraction of windows whose label matches the truth under the best of the
/// two label permutations (k = 2).
fn accuracy2(truth: &[u32], labels: &[u32]) -> f64 {
    let same = truth.iter().zip(labels).filter(|(a, b)| a == b).count();
    same.max(truth.len() - same) as f64 / truth.len() as f64
}

/// Φ(x), the standard normal CDF (Abramowitz–Stegun 7.1.26, |error| < 1.5e-7).
fn phi(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.327_591_1 * x.abs() / std::f64::consts::SQRT_2);
    let y = 1.0
        - (((((1.061_405_429 * t - 1.453_152_027) * t) + 1.421_413_741) * t - 0.284_496_736) * t
            + 0.254_829_592)
            * t
            * (-(x * x) / 2.0).exp();
    0.5 * (1.0 + if x >= 0.0 { y } else { -y })
}

fn gmm(x: &[f64], d: usize, k: usize) -> GmmEm {
    GmmEm::fit(
        x,
        d,
        &GmmEmParams::new(k).with_init(GmmInit::KMeans(KMeansInit::Kkz)),
    )
    .unwrap()
}

/// Two unit-variance 2-D classes whose means are `sep` apart, in patches of
/// `patch` windows.
fn two_class_drive(n: usize, patch: usize, sep: f64, seed: u64) -> (Vec<f64>, Vec<u32>) {
    drive(n, 2, patch, sep, seed)
}

/// [`two_class_drive`] in d dimensions (the classes differ in the first).
fn drive(n: usize, d: usize, patch: usize, sep: f64, seed: u64) -> (Vec<f64>, Vec<u32>) {
    let mut r = Normal(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut x = Vec::with_capacity(d * n);
    let mut truth = Vec::with_capacity(n);
    for i in 0..n {
        let c = ((i / patch) % 2) as u32;
        x.push(sep * f64::from(c) + r.next());
        for _ in 1..d {
            x.push(r.next());
        }
        truth.push(c);
    }
    (x, truth)
}

/// Overlapping classes in long patches: no labelling of single windows can
/// beat the Bayes accuracy Φ(Δ/2) = 0.841 (Δ = 2), so the GMM provably errs
/// on about 16 % of the windows; MRF-EM, which sees the patches, must beat
/// that bound by 8 points and the GMM by 10, on every one of five drives.
#[test]
fn mrf_beats_the_per_window_bayes_bound_on_overlapping_classes_in_long_patches() {
    let bayes = phi(1.0);
    assert!((bayes - 0.841_344_7).abs() < 1e-6);
    for seed in 1..=5u64 {
        let (x, truth) = two_class_drive(1200, 40, 2.0, seed);
        let g = gmm(&x, 2, 2);
        let acc_gmm = accuracy2(&truth, &g.labels);
        // Sampling slack for 1200 windows: 3 standard errors ≈ 0.032.
        assert!(acc_gmm <= bayes + 0.032, "seed {seed}: GMM {acc_gmm}");
        let m = MrfEm::fit(&x, 2, &[1200], &g.model, &MrfEmParams::new(8)).unwrap();
        let acc_mrf = accuracy2(&truth, &m.labels);
        assert!(
            acc_mrf >= bayes + 0.08 && acc_mrf >= acc_gmm + 0.10,
            "seed {seed}: MRF {acc_mrf} vs GMM {acc_gmm}, Bayes {bayes}"
        );
        assert!(!m.checks.below_start() && m.checks.stopped.is_none());
        assert_eq!((m.checks.start_clusters, m.checks.final_clusters), (2, 2));
    }
}

/// A third class that only ever occurs as single windows among long patches
/// of the other two (every 25th window, 40 in all, 2.5σ off the first
/// class): the GMM gives it a component of its own, and the neighbour
/// products, whose neighbours never belong to it, drain it at S = 16 until
/// it labels no window (iteration 4). The default rule must fire, be
/// reported, and return the iterate before (which still labels three
/// clusters, and equals the run stopped there); `VanishRule::Continue`
/// iterates on until an M-step leaves the component no weight, an error (the
/// path the BorealTC report used to drop).
#[test]
fn a_component_that_only_lives_in_isolated_windows_vanishes_and_is_reported() {
    let n = 1000;
    let mut r = Normal(7);
    let mut x = Vec::with_capacity(2 * n);
    for i in 0..n {
        let (cx, cy) = if i % 25 == 12 {
            (0.0, 2.5)
        } else if (i / 100) % 2 == 0 {
            (0.0, 0.0)
        } else {
            (8.0, 0.0)
        };
        x.push(cx + r.next());
        x.push(cy + r.next());
    }
    let g = gmm(&x, 2, 3);
    let sizes = |l: &[u32]| {
        (0..3)
            .map(|j| l.iter().filter(|&&v| v == j).count())
            .collect::<Vec<_>>()
    };
    let gsizes = sizes(&g.labels);
    let isolated = (0..3).min_by_key(|&j| gsizes[j]).unwrap();
    assert!(
        (30..=200).contains(&gsizes[isolated]),
        "the GMM gives the isolated class a component: {gsizes:?}"
    );
    let p = MrfEmParams::new(16);
    let m = MrfEm::fit(&x, 2, &[n], &g.model, &p).unwrap();
    let c = &m.checks;
    assert_eq!(c.start_clusters, 3);
    assert_eq!(c.vanished, vec![isolated], "{c:?}");
    assert_eq!(c.vanished_iterates, 1, "{c:?}");
    let Some(MrfStop::Vanished {
        iteration,
        components,
    }) = &c.stopped
    else {
        panic!("{c:?}");
    };
    assert_eq!(components, &vec![isolated]);
    assert_eq!(m.iterations + 1, *iteration);
    assert!(!m.converged);
    assert_eq!(c.final_clusters, 3);
    assert!(!c.below_start());
    assert!(sizes(&m.labels)[isolated] >= 1);
    // The returned state is the run stopped at that iterate.
    let at = MrfEm::fit(
        &x,
        2,
        &[n],
        &g.model,
        &MrfEmParams {
            max_iter: m.iterations,
            ..p
        },
    )
    .unwrap();
    assert_eq!(at.labels, m.labels);
    assert_eq!(at.objective, m.objective);
    assert_eq!(at.components, m.components);
    assert!(at.checks.stopped.is_none());
    // Iterating on empties the component completely.
    let on = MrfEm::fit(
        &x,
        2,
        &[n],
        &g.model,
        &MrfEmParams {
            vanish: VanishRule::Continue,
            tol: 0.0,
            max_iter: 200,
            ..p
        },
    );
    assert!(
        matches!(
            on,
            Err(terrain_cluster::ClusterError::EmptyComponent { component, .. })
                if component == isolated
        ),
        "{on:?}"
    );
}

/// An L2 decrease beyond the tolerance is counted, and with
/// `DecreaseRule::LastGood` the run stops before it; a tolerance no drop can
/// exceed counts nothing.
#[test]
fn objective_decreases_are_counted_and_can_stop_the_run() {
    let mut found = false;
    for seed in 1..=10u64 {
        let (x, _) = two_class_drive(300, 7, 1.5, seed);
        let g = gmm(&x, 2, 2);
        let p = MrfEmParams {
            tol: 0.0,
            max_iter: 40,
            decrease_tol: 0.0,
            ..MrfEmParams::new(16)
        };
        let m = MrfEm::fit(&x, 2, &[300], &g.model, &p).unwrap();
        let drops = m
            .objective
            .windows(2)
            .skip(1)
            .filter(|w| w[1] < w[0])
            .count();
        if m.checks.stopped.is_none() {
            assert_eq!(m.checks.decreases, drops, "seed {seed}");
        }
        if drops == 0 {
            continue;
        }
        found = true;
        let stop = MrfEm::fit(
            &x,
            2,
            &[300],
            &g.model,
            &MrfEmParams {
                on_decrease: terrain_cluster::DecreaseRule::LastGood,
                vanish: VanishRule::Continue,
                ..p
            },
        )
        .unwrap();
        let Some(MrfStop::Decrease {
            iteration,
            relative,
        }) = stop.checks.stopped
        else {
            panic!("seed {seed}: {:?}", stop.checks);
        };
        assert!(relative > 0.0 && iteration >= 2);
        assert_eq!(stop.iterations + 1, iteration);
        assert!(stop.objective.windows(2).skip(1).all(|w| w[1] >= w[0]));
        let lax = MrfEm::fit(
            &x,
            2,
            &[300],
            &g.model,
            &MrfEmParams {
                decrease_tol: 1e9,
                ..p
            },
        )
        .unwrap();
        assert_eq!(lax.checks.decreases, 0);
    }
    assert!(
        found,
        "no drive with an L2 decrease: the test exercises nothing"
    );
}

/// Noise-like classes in patches of 2 windows: no window has a neighbour
/// of its own patch on both sides, so a perfect test gives S_i = 0 and S̄ = 0,
/// but the χ² test in 20 dimensions accepts most neighbours of either class
/// and the unbounded S̄ spans two patches on each side. The dwell bound caps
/// it at what the k-means labels' runs support, and the recording-length
/// bound caps it by the longest recording.
#[test]
fn the_dwell_and_length_bounds_cap_an_estimate_that_runs_past_the_patches() {
    let (patch, d) = (2, 20);
    let (x, _) = drive(2000, d, patch, 0.5, 3);
    let free = NeighbourSize::estimate(&x, d, &[2000], &NeighbourSizeParams::new(2)).unwrap();
    let bounded = NeighbourSize::estimate(
        &x,
        d,
        &[2000],
        &NeighbourSizeParams {
            bound: SizeBound::DwellAndLength,
            ..NeighbourSizeParams::new(2)
        },
    )
    .unwrap();
    assert_eq!(free.size, free.unbounded);
    assert_eq!(bounded.unbounded, free.size);
    assert_eq!(bounded.per_window, free.per_window);
    // Too large: every window's set crosses a patch change on both sides.
    assert!(free.size >= 2 * patch, "unbounded {}", free.size);
    assert_eq!(bounded.size, 0, "dwell cap {}", bounded.dwell_bound);
    assert_eq!(
        bounded.size,
        free.size.min(bounded.dwell_bound).min(bounded.length_bound)
    );
    // On labels that follow patches of 20 exactly the dwell cap is the
    // perfect test's statistic rounded down: S_i = 2·min(m, 19 − m), mean 9
    // → 2·⌊4.5⌋ = 8 (the χ² estimate rounds halves up, to 10).
    let (y, truth) = two_class_drive(400, 20, 12.0, 4);
    let capped = NeighbourSizeParams {
        bound: SizeBound::DwellAndLength,
        ..NeighbourSizeParams::new(2)
    };
    let clean = NeighbourSize::from_labels(&y, 2, &[400], &truth, &capped).unwrap();
    assert_eq!(clean.dwell_bound, 8);
    assert_eq!(clean.size, clean.unbounded.min(8));
    // Recordings of 5 windows: no set larger than 4 fits in one.
    let short = NeighbourSize::from_labels(&y, 2, &[5; 80], &truth, &capped).unwrap();
    assert_eq!(short.length_bound, 4);
    assert!(short.size <= 4);
    let seven = NeighbourSize::from_labels(&y, 2, &[7, 393], &truth, &capped).unwrap();
    assert_eq!(seven.length_bound, 392);
}
