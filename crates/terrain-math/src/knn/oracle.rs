//! The brute-force oracle of [`ExactKnn`](super::ExactKnn): every row's
//! squared distance, a full sort by `(distance², index)`, the first k. No
//! pruning and no insertion rule to share a bug with the fast paths.

/// The k nearest rows of `q` among the rows of the row-major `n × d` matrix
/// `x`, nearest first, ties to the lower index, as `(distance², index)` pairs
/// (fewer if n < k). Distances are summed in dimension order, as the fast paths
/// sum them.
///
/// # Panics
/// If `q` is shorter than d or d = 0 (caller bugs).
pub fn brute_force(x: &[f64], d: usize, q: &[f64], k: usize) -> Vec<(f64, usize)> {
    let mut all: Vec<(f64, usize)> = x
        .chunks_exact(d)
        .enumerate()
        .map(|(i, row)| {
            let mut s = 0.0;
            for (a, b) in row.iter().zip(&q[..d]) {
                let t = a - b;
                s += t * t;
            }
            (s, i)
        })
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    all.truncate(k);
    all
}
