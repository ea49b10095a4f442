//! Deterministic data parallelism over rows.
//!
//! Rows are cut into chunks of a fixed size (not one per thread), partial
//! results are collected in chunk order and combined sequentially, so every
//! reduction gives the same bits whatever the size of the rayon pool.

/// Rows per parallel chunk: the one constant of terrain-math, which k-means
/// uses too, so that every reduction of the clustering pipeline cuts the rows
/// alike.
pub(crate) use terrain_math::par::CHUNK_ROWS;
