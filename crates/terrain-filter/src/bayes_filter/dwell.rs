//! The expected-dwell transition model (issue #13 item 5; beyond the
//! dissertation): an HMM forward filter whose transition matrix comes from
//! how long the vehicle is expected to stay on one terrain, not from recent
//! predictions.
//!
//! With an expected dwell of D windows and a geometric dwell time (the
//! memoryless HMM's), the probability of staying on the terrain from one
//! window to the next is `s = 1 − 1/D`, and a change goes to each of the
//! other k − 1 classes alike:
//!
//! ```text
//! m_ii = 1 − 1/D,   m_ij = 1 / (D·(k − 1)),  i ≠ j   (columns sum to 1)
//! ```
//!
//! The window schemes re-estimate `m_ii` from the last predictions, so a
//! run of confident wrong windows lowers the stay probability exactly when
//! the filter should resist them; here it is fixed, so one wrong window, or
//! a few, must outweigh `s / (1 − s)·(k − 1) = (D − 1)(k − 1)` to one in the
//! prior before the filtered class moves. D is
//! [`TransitionScheme::ExpectedDwell`]'s parameter, ≥ 2 (D = 1 would make
//! staying impossible); the filter experiment takes it from the training
//! runs' mean length. The MSPRT hold after the filter is the same as for
//! the other schemes.
//!
//! [`predict_dwell`] computes `M·p` in O(k) with non-negative terms only
//! (prefix and suffix sums, as [`predict`](super::predict)), no allocation.

/// The stay probability `1 − 1/D` of an expected dwell of `dwell` windows.
pub fn dwell_stay_probability(dwell: usize) -> f64 {
    1.0 - 1.0 / dwell as f64
}

/// The prediction `(M·p)_i = s·p_i + (1 − s)/(k − 1)·Σ_{j≠i} p_j` of the
/// expected-dwell model with `s = 1 − 1/dwell`, written to `out`.
///
/// # Panics
///
/// If `prev` and `out` differ in length or hold fewer than 2 entries, or
/// `dwell < 1` (caller bugs; [`BayesFilterParams`](super::BayesFilterParams)
/// validates the scheme).
pub fn predict_dwell(dwell: usize, prev: &[f64], out: &mut [f64]) {
    let k = prev.len();
    assert!(
        k >= 2 && out.len() == k,
        "prev and out must have the same length ≥ 2"
    );
    assert!(dwell >= 1, "the expected dwell must be at least 1 window");
    let stay = dwell_stay_probability(dwell);
    let leave = 1.0 / (dwell as f64 * (k - 1) as f64);
    // out[i] = Σ_{j<i} p_j, then + Σ_{j>i} p_j: no 1 − p_i cancellation.
    let mut prefix = 0.0;
    for (o, &p) in out.iter_mut().zip(prev) {
        *o = prefix;
        prefix += p;
    }
    let mut suffix = 0.0;
    for i in (0..k).rev() {
        out[i] = stay * prev[i] + leave * (out[i] + suffix);
        suffix += prev[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_the_matrix_product() {
        for (dwell, prev) in [
            (2, vec![0.5, 0.5]),
            (10, vec![0.2, 0.7, 0.1]),
            (300, vec![0.0, 0.25, 0.25, 0.5]),
        ] {
            let k = prev.len();
            let s = 1.0 - 1.0 / dwell as f64;
            let m = |i: usize, j: usize| {
                if i == j {
                    s
                } else {
                    (1.0 - s) / (k - 1) as f64
                }
            };
            let mut out = vec![0.0; k];
            predict_dwell(dwell, &prev, &mut out);
            for (i, o) in out.iter().enumerate() {
                let naive: f64 = (0..k).map(|j| m(i, j) * prev[j]).sum();
                assert!((o - naive).abs() < 1e-15, "{i}: {o} vs {naive}");
            }
            assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        }
        assert_eq!(dwell_stay_probability(4), 0.75);
    }
}
