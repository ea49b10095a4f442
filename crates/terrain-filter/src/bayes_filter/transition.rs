//! Transition matrices of the posterior Bayes filter (dissertation §4.4.1, §4.5.1;
//! ALGORITHMS.md §3.2, errata E18 and E19).
//!
//! The matrix is column-stochastic: `m_ij = p(c_t = i | c_{t−1} = j)`. For the
//! two window schemes it is built from the window `W` of recent *unfiltered*
//! predictions `a_τ = argmax_j P_τ(j)`:
//!
//! ```text
//! n_i  = #{τ ∈ W : a_τ = i}          absolute count (E18: not a relative frequency)
//! m_ii = (n_i + 1) / (|W| + k)       Laplace estimate (E18: |W|, not n)
//! m_ij = (1 − m_jj) / (k − 1), i ≠ j (E19: m_jj, so that every column sums to 1)
//! ```
//!
//! The static scheme (Grundmann) has `m_ij = 1/k`, so the prediction is uniform
//! and the filter is memoryless (`p_t ≡ P_t`, ALGORITHMS.md §3.2).
//!
//! The filter never forms the k × k matrix: [`predict`] computes `M·p` in O(k)
//! with non-negative terms only (no cancellation). [`write_transition_matrix`]
//! forms it explicitly, for diagnostics and tests.

use std::fmt;

use serde::{Deserialize, Serialize};

/// How the transition matrix is estimated (ALGORITHMS.md §3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum TransitionScheme {
    /// `m_ij = 1/k` for all i, j (Grundmann et al.): the prediction is uniform, so
    /// the filtered posterior equals the classifier posterior and every gain over
    /// the single observation comes from the MSPRT hold.
    Static,
    /// The window holds the last `w` unfiltered predictions (`min(w, t)` at the
    /// start); `w ≥ 1`. The dissertation's grid is w ∈ {2, 4, 8, 16, 32}.
    ConstantWindow(usize),
    /// The window is reset, halved or grown by the flow chart of Fig. 4.2
    /// (ALGORITHMS.md §3.3). The default: the dissertation's proposal, with no
    /// user parameter.
    #[default]
    AdaptiveWindow,
    /// An HMM forward filter with the fixed stay probability `1 − 1/D` of an
    /// expected dwell of D windows, D ≥ 2 (`dwell.rs`; beyond the
    /// dissertation, not among [`CANDIDATES`](Self::CANDIDATES)). No window.
    ExpectedDwell(usize),
}

impl TransitionScheme {
    /// The dissertation's candidate schemes (§5.4.1): static, constant windows
    /// w = 2, 4, 8, 16, 32, and adaptive, in that order.
    pub const CANDIDATES: [TransitionScheme; 7] = [
        TransitionScheme::Static,
        TransitionScheme::ConstantWindow(2),
        TransitionScheme::ConstantWindow(4),
        TransitionScheme::ConstantWindow(8),
        TransitionScheme::ConstantWindow(16),
        TransitionScheme::ConstantWindow(32),
        TransitionScheme::AdaptiveWindow,
    ];

    /// Whether the scheme keeps a window of predictions.
    pub fn uses_window(self) -> bool {
        !matches!(
            self,
            TransitionScheme::Static | TransitionScheme::ExpectedDwell(_)
        )
    }
}

impl fmt::Display for TransitionScheme {
    /// The dissertation's column names: `static`, `w=8`, `adapt`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            TransitionScheme::Static => f.write_str("static"),
            TransitionScheme::ConstantWindow(w) => write!(f, "w={w}"),
            TransitionScheme::AdaptiveWindow => f.write_str("adapt"),
            TransitionScheme::ExpectedDwell(d) => write!(f, "dwell={d}"),
        }
    }
}

/// Diagonal entry `m_ii = (n_i + 1) / (|W| + k)` for a class with `count = n_i`
/// predictions in a window of `window_len = |W|` predictions and `k` classes.
pub fn stay_probability(count: u32, window_len: usize, k: usize) -> f64 {
    (f64::from(count) + 1.0) / (window_len + k) as f64
}

/// Writes the window schemes' column-stochastic transition matrix, row-major:
/// `out[i·k + j] = m_ij`, with `k = counts.len()` and `counts[i] = n_i`.
///
/// # Panics
///
/// If `counts.len() < 2` or `out.len() != k²` (caller bugs).
pub fn write_transition_matrix(counts: &[u32], window_len: usize, out: &mut [f64]) {
    let k = counts.len();
    assert!(
        k >= 2,
        "a transition matrix needs at least 2 classes, got {k}"
    );
    assert_eq!(out.len(), k * k, "out must hold k² = {} entries", k * k);
    for j in 0..k {
        let stay = stay_probability(counts[j], window_len, k);
        let leave = (1.0 - stay) / (k - 1) as f64;
        for i in 0..k {
            out[i * k + j] = if i == j { stay } else { leave };
        }
    }
}

/// The prediction `(M·p)_i = Σ_j m_ij·p_j` of the window schemes, written to `out`.
///
/// `counts[i] = n_i` are the class counts of a window of `window_len` predictions
/// (`Σ counts = window_len`), `prev` the previous filtered posterior. With
/// `L = |W|` and `c_j = (L + k − 1 − n_j)·p_j ≥ 0` (the mass leaving class j,
/// times `L + k`),
///
/// ```text
/// (M·p)_i = [ (k − 1)(n_i + 1)·p_i + Σ_{j≠i} c_j ] / ((L + k)(k − 1)),
/// ```
///
/// and `Σ_{j≠i} c_j` is a prefix plus a suffix sum, so every step adds
/// non-negative numbers and the integer weights are exact in f64. O(k), no
/// allocation.
///
/// # Panics
///
/// If `counts`, `prev` and `out` differ in length or hold fewer than 2 entries
/// (caller bugs).
pub fn predict(counts: &[u32], window_len: usize, prev: &[f64], out: &mut [f64]) {
    let k = counts.len();
    assert!(
        k >= 2,
        "a transition matrix needs at least 2 classes, got {k}"
    );
    assert!(
        prev.len() == k && out.len() == k,
        "counts, prev and out must have the same length"
    );
    let total = (window_len + k) as f64;
    let leave = |j: usize| (total - 1.0 - f64::from(counts[j])) * prev[j];
    // Forward pass: out[i] = Σ_{j<i} c_j.
    let mut prefix = 0.0;
    for (j, o) in out.iter_mut().enumerate() {
        *o = prefix;
        prefix += leave(j);
    }
    // Backward pass: add Σ_{j>i} c_j and the diagonal term.
    let km1 = (k - 1) as f64;
    let scale = 1.0 / (total * km1);
    let mut suffix = 0.0;
    for i in (0..k).rev() {
        let stay = km1 * (f64::from(counts[i]) + 1.0) * prev[i];
        out[i] = (stay + out[i] + suffix) * scale;
        suffix += leave(i);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_sum_to_one_and_diagonal_is_laplace() {
        // E19: with (1 − m_ii)/(k − 1) the columns would not sum to 1.
        let counts = [3, 0, 1, 4];
        let len = 8;
        let k = counts.len();
        let mut m = [0.0; 16];
        write_transition_matrix(&counts, len, &mut m);
        for j in 0..k {
            let col: f64 = (0..k).map(|i| m[i * k + j]).sum();
            assert!((col - 1.0).abs() < 1e-15, "column {j} sums to {col}");
            assert_eq!(m[j * k + j], (counts[j] as f64 + 1.0) / 12.0);
        }
        // m_01 = (1 − m_11)/(k − 1) = (1 − 1/12)/3.
        assert!((m[1] - (11.0 / 12.0) / 3.0).abs() < 1e-16);
    }

    #[test]
    fn predict_equals_the_matrix_product() {
        let counts = [2, 0, 5];
        let prev = [0.2, 0.7, 0.1];
        let mut m = [0.0; 9];
        write_transition_matrix(&counts, 7, &mut m);
        let mut out = [0.0; 3];
        predict(&counts, 7, &prev, &mut out);
        for i in 0..3 {
            let naive: f64 = (0..3).map(|j| m[i * 3 + j] * prev[j]).sum();
            assert!((out[i] - naive).abs() < 1e-15, "{i}: {} vs {naive}", out[i]);
        }
        assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-15);
    }

    #[test]
    fn candidates_and_names() {
        let names: Vec<String> = TransitionScheme::CANDIDATES
            .iter()
            .map(ToString::to_string)
            .collect();
        assert_eq!(
            names,
            ["static", "w=2", "w=4", "w=8", "w=16", "w=32", "adapt"]
        );
        assert!(!TransitionScheme::Static.uses_window());
        assert!(!TransitionScheme::ExpectedDwell(30).uses_window());
        assert_eq!(TransitionScheme::ExpectedDwell(30).to_string(), "dwell=30");
        let json = serde_json::to_string(&TransitionScheme::ExpectedDwell(30)).unwrap();
        assert_eq!(json, r#"{"ExpectedDwell":30}"#);
        assert_eq!(
            TransitionScheme::default(),
            TransitionScheme::AdaptiveWindow
        );
        let json = serde_json::to_string(&TransitionScheme::ConstantWindow(8)).unwrap();
        assert_eq!(json, r#"{"ConstantWindow":8}"#);
    }
}
