//! Property tests across the metrics: symmetry, invariance to relabelling, 1 for
//! identical partitions, ranges.

use proptest::prelude::*;

use super::*;

/// Two labellings of the same length, 1..=max_n samples, labels in 0..k and 0..k_est.
fn labellings(max_n: usize) -> impl Strategy<Value = (Vec<u32>, Vec<u32>)> {
    (1..=max_n, 1u32..=6, 1u32..=7).prop_flat_map(|(n, k, k_est)| {
        (
            prop::collection::vec(0..k, n),
            prop::collection::vec(0..k_est, n),
        )
    })
}

/// An injective map on u32: multiplication by an odd number, then xor.
fn relabel(labels: &[u32], odd: u32, xor: u32) -> Vec<u32> {
    labels
        .iter()
        .map(|&l| l.wrapping_mul(odd | 1) ^ xor)
        .collect()
}

/// All the partition metrics of a pair, as bits, for exact comparison.
fn scores(truth: &[u32], pred: &[u32]) -> [u64; 7] {
    let c = Contingency::new(truth, pred).unwrap();
    [
        c.rand_index(),
        c.adjusted_rand_index(),
        c.mutual_information(),
        c.normalized_mutual_information(),
        c.expected_mutual_information(),
        c.adjusted_mutual_information(),
        c.hungarian_matching().tpr(),
    ]
    .map(f64::to_bits)
}

proptest! {
    // No failure persistence: regression files would land outside this module's
    // folder; a failure prints its minimal input instead.
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn symmetric((truth, pred) in labellings(40)) {
        let (c, t) = (Contingency::new(&truth, &pred).unwrap(), Contingency::new(&pred, &truth).unwrap());
        // The pair counts swap exactly, so RI and ARI are bit-identical.
        prop_assert_eq!(c.rand_index().to_bits(), t.rand_index().to_bits());
        prop_assert_eq!(c.adjusted_rand_index().to_bits(), t.adjusted_rand_index().to_bits());
        // MI, NMI, EMI and AMI sum in another order: equal to a few ulps.
        prop_assert!((c.mutual_information() - t.mutual_information()).abs() <= 1e-14);
        prop_assert!((c.normalized_mutual_information() - t.normalized_mutual_information()).abs() <= 1e-12);
        prop_assert!((c.expected_mutual_information() - t.expected_mutual_information()).abs() <= 1e-13);
        prop_assert!((c.adjusted_mutual_information() - t.adjusted_mutual_information()).abs() <= 1e-10);
    }

    #[test]
    fn invariant_to_relabelling(
        (truth, pred) in labellings(40),
        odd_t in any::<u32>(), xor_t in any::<u32>(),
        odd_p in any::<u32>(), xor_p in any::<u32>(),
    ) {
        let truth2 = relabel(&truth, odd_t, xor_t);
        let pred2 = relabel(&pred, odd_p, xor_p);
        prop_assert_eq!(scores(&truth, &pred), scores(&truth2, &pred2));
        // Split breaks majority ties by the lowest class label (A2), so it is only
        // invariant to order-preserving relabelling of the truth (any of the
        // prediction).
        let truth_monotone: Vec<u32> = truth.iter().map(|&l| 3 * l + 5).collect();
        let (s, s2) = (split(&truth, &pred).unwrap(), split(&truth_monotone, &pred2).unwrap());
        let counts: Vec<usize> = s.iter().map(|s| s.clusters).collect();
        let counts2: Vec<usize> = s2.iter().map(|s| s.clusters).collect();
        prop_assert_eq!(counts, counts2);
        // Purity > 0.95 implies a unique majority, so aggregation is label-free.
        let params = AggregationParams::default();
        let a = purity_aggregation(&truth, &pred, &params).unwrap();
        let a2 = purity_aggregation(&truth2, &pred2, &params).unwrap();
        prop_assert_eq!(a.labels(), a2.labels());
    }

    #[test]
    fn identical_partitions_score_one((truth, _) in labellings(40), odd in any::<u32>(), xor in any::<u32>()) {
        let pred = relabel(&truth, odd, xor);
        let c = Contingency::new(&truth, &pred).unwrap();
        prop_assert_eq!(c.rand_index(), 1.0);
        prop_assert_eq!(c.adjusted_rand_index(), 1.0);
        prop_assert!((c.normalized_mutual_information() - 1.0).abs() <= 1e-12);
        prop_assert!((c.adjusted_mutual_information() - 1.0).abs() <= 1e-9);
        prop_assert_eq!(c.hungarian_matching().tpr(), 1.0);
        prop_assert_eq!(average_tpr(&truth, &truth).unwrap(), 1.0);
        let agg = purity_aggregation(&truth, &pred, &AggregationParams::default()).unwrap();
        prop_assert_eq!(agg.k_est(), c.n_rows());
    }

    #[test]
    fn ranges((truth, pred) in labellings(60)) {
        let c = Contingency::new(&truth, &pred).unwrap();
        let m = c.hungarian_matching();
        prop_assert!((0.0..=1.0).contains(&m.tpr()));
        prop_assert!(m.matched() <= c.n_samples());
        let tpr = average_tpr(&truth, &pred).unwrap();
        prop_assert!((0.0..=1.0).contains(&tpr));
        prop_assert!((0.0..=1.0).contains(&c.rand_index()));
        let ari = c.adjusted_rand_index();
        prop_assert!((-0.5 - 1e-12..=1.0).contains(&ari), "ARI {}", ari);
        prop_assert!(c.mutual_information() >= 0.0);
        prop_assert!(c.mutual_information() <= c.entropy_truth().min(c.entropy_pred()) + 1e-12);
        let nmi = c.normalized_mutual_information();
        prop_assert!((0.0..=1.0 + 1e-12).contains(&nmi), "NMI {}", nmi);
        prop_assert!(c.adjusted_mutual_information() <= 1.0 + 1e-9);
        prop_assert!(c.expected_mutual_information() >= -1e-15);
    }

    #[test]
    fn hungarian_matching_is_a_matching((truth, pred) in labellings(60)) {
        let c = Contingency::new(&truth, &pred).unwrap();
        let m = c.hungarian_matching();
        let classes: Vec<u32> = m.mapping().iter().filter_map(|x| x.class).collect();
        let mut unique = classes.clone();
        unique.sort_unstable();
        unique.dedup();
        prop_assert_eq!(unique.len(), classes.len(), "two clusters matched to one class");
        prop_assert_eq!(classes.len(), c.n_rows().min(c.n_cols()));
        prop_assert_eq!(m.mapping().iter().map(|x| x.matched).sum::<usize>(), m.matched());
        // At least as good as the identity-free greedy bound: the largest cell.
        let largest = c.cells().iter().map(|x| x.count).max().unwrap_or(0);
        prop_assert!(m.matched() >= largest);
    }

    #[test]
    fn split_sums_to_k_est_and_aggregation_coarsens((truth, pred) in labellings(60), t in 0.0f64..1.0) {
        let c = Contingency::new(&truth, &pred).unwrap();
        let s = c.split();
        prop_assert_eq!(s.len(), c.n_rows());
        prop_assert_eq!(s.iter().map(|s| s.clusters).sum::<usize>(), c.n_cols());
        let agg = purity_aggregation(&truth, &pred, &AggregationParams::new(t).unwrap()).unwrap();
        prop_assert!(agg.k_est() <= c.n_cols());
        prop_assert_eq!(agg.labels().len(), truth.len());
        // Aggregation only merges: samples of one cluster share a new label.
        for i in 0..pred.len() {
            for j in 0..pred.len() {
                if pred[i] == pred[j] {
                    prop_assert_eq!(agg.labels()[i], agg.labels()[j]);
                }
            }
        }
        let clusters: usize = agg.groups().iter().map(|g| g.clusters.len()).sum();
        prop_assert_eq!(clusters, c.n_cols());
    }
}
