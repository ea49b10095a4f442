//! Deterministic data parallelism over rows.
//!
//! Rows are cut into chunks of a fixed size (not one per thread), partial
//! results are collected in chunk order and combined sequentially, so every
//! reduction gives the same bits whatever the size of the rayon pool.

/// Rows per parallel chunk. Large enough to amortise rayon's overhead (a chunk
/// of 6-feature rows is ~100 kB), small enough to balance 2–16 threads on the
/// 10⁴–10⁵-window drives of the thesis. Part of the results: reductions are
/// summed chunk by chunk, so a change moves the last bits of k-means centres.
pub const CHUNK_ROWS: usize = 2048;
