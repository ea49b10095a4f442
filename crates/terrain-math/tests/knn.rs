//! Every search of `ExactKnn` against the brute-force oracle, bit for bit.

#![allow(clippy::unwrap_used)]

use terrain_math::knn::brute_force;
use terrain_math::{CheckError, ExactKnn, KnnSearch, MathError};

/// A small LCG in [0, 1): reproducible data without a rand dependency.
fn lcg(seed: u64, n: usize) -> Vec<f64> {
    let mut s = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}

const SEARCHES: [KnnSearch; 4] = [
    KnnSearch::Auto,
    KnnSearch::PrincipalAxes,
    KnnSearch::Scan,
    KnnSearch::KdTree,
];

fn check_against_oracle(x: &[f64], d: usize, queries: &[f64], k: usize) {
    for search in SEARCHES {
        let knn = ExactKnn::new(x, d, search).unwrap();
        assert_ne!(knn.search(), KnnSearch::Auto);
        let mut scratch = vec![0.0; knn.scratch_len(k)];
        for q in queries.chunks(d) {
            knn.nearest(q, k, &mut scratch).unwrap();
            let want = brute_force(x, d, q, k);
            let got: Vec<(u64, usize)> = (0..k)
                .map(|j| {
                    let p = scratch[k + j] as usize;
                    (scratch[j].to_bits(), knn.order()[p] as usize)
                })
                .collect();
            let want: Vec<(u64, usize)> = want.iter().map(|&(s, i)| (s.to_bits(), i)).collect();
            assert_eq!(got, want, "{search:?}, d = {d}, k = {k}, query {q:?}");
        }
    }
}

#[test]
fn continuous_data() {
    for &(n, d, k) in &[
        (500, 3, 7),
        (300, 8, 1),
        (257, 5, 32),
        (40, 2, 40),
        (200, 1, 3),
        (150, 20, 9),
    ] {
        let x: Vec<f64> = lcg(n as u64 + d as u64, n * d)
            .iter()
            .map(|v| 2.0 * v - 1.0)
            .collect();
        let q: Vec<f64> = lcg(7 + d as u64, 40 * d)
            .iter()
            .map(|v| 3.0 * v - 1.5)
            .collect();
        check_against_oracle(&x, d, &q, k);
    }
}

#[test]
fn ties_go_to_the_lower_index() {
    // An integer grid with many duplicates: almost every distance ties.
    let (n, d) = (400, 3);
    let x: Vec<f64> = lcg(11, n * d).iter().map(|v| (v * 4.0).floor()).collect();
    let q: Vec<f64> = lcg(12, 60 * d)
        .iter()
        .map(|v| (v * 8.0).floor() * 0.5)
        .collect();
    for k in [1, 2, 5, 16, 31] {
        check_against_oracle(&x, d, &q, k);
    }
    // Correlated and far from the origin: the rotation and its margin matter.
    let u = lcg(13, n * 2);
    let x: Vec<f64> = (0..n)
        .flat_map(|i| {
            let a = (u[2 * i] * 7.0).floor() - 3.0;
            let b = (u[2 * i + 1] * 3.0).floor() - 1.0;
            [1e3 + 10.0 * a, 1e3 + 10.0 * a + b, -5.0 + 0.1 * b]
        })
        .collect();
    let q: Vec<f64> = lcg(14, 60)
        .iter()
        .flat_map(|v| {
            let a = (v * 9.0).floor() - 4.0;
            [1e3 + 10.0 * a, 1e3 + 10.0 * a, -5.0]
        })
        .collect();
    for k in [1, 3, 17] {
        check_against_oracle(&x, 3, &q, k);
    }
    // All rows identical (more than a leaf's worth): the lowest indices win.
    check_against_oracle(&[1.0; 40], 1, &[1.0, 0.0], 4);
}

#[test]
fn inputs_are_checked() {
    assert!(matches!(
        ExactKnn::new(&[1.0, 2.0, 3.0], 2, KnnSearch::Auto),
        Err(MathError::Check(CheckError::Length { .. }))
    ));
    assert!(matches!(
        ExactKnn::new(&[1.0, f64::NAN], 1, KnnSearch::Auto),
        Err(MathError::Check(CheckError::NonFinite { index: 1, .. }))
    ));
    let knn = ExactKnn::new(&[0.0, 1.0, 2.0], 1, KnnSearch::KdTree).unwrap();
    assert_eq!((knn.len(), knn.dim(), knn.is_empty()), (3, 1, false));
    let mut s = vec![0.0; knn.scratch_len(3)];
    assert!(knn.nearest(&[0.0], 0, &mut s).is_err());
    assert!(knn.nearest(&[0.0], 4, &mut s).is_err());
    assert!(knn.nearest(&[0.0, 0.0], 1, &mut s).is_err());
    assert!(knn.nearest(&[0.0], 3, &mut s[..7]).is_err());
    knn.nearest(&[1.6], 3, &mut s).unwrap();
    let order: Vec<u32> = s[3..6].iter().map(|&p| knn.order()[p as usize]).collect();
    assert_eq!(order, vec![2, 1, 0]);
}

/// Model files name the search in snake case; `Auto` resolves by dimension.
#[test]
fn search_names_and_resolution() {
    let names: Vec<String> = SEARCHES
        .iter()
        .map(|s| serde_json::to_string(s).unwrap())
        .collect();
    assert_eq!(
        names,
        ["\"auto\"", "\"principal_axes\"", "\"scan\"", "\"kd_tree\""]
    );
    let back: KnnSearch = serde_json::from_str("\"kd_tree\"").unwrap();
    assert_eq!(back, KnnSearch::KdTree);
    assert_eq!(
        KnnSearch::Auto.resolve(terrain_math::KD_TREE_MAX_DIM),
        KnnSearch::KdTree
    );
    assert_eq!(
        KnnSearch::Auto.resolve(terrain_math::KD_TREE_MAX_DIM + 1),
        KnnSearch::PrincipalAxes
    );
    assert_eq!(KnnSearch::Scan.resolve(1), KnnSearch::Scan);
}
