//! Numeric building blocks shared by the filter and cluster crates: exact
//! nearest-neighbour search, k-means, parameter checks.
//!
//! It sits at the bottom of the workspace (it depends on no workspace crate)
//! so that the filter and the cluster crates, which are siblings, share these
//! pieces without depending on each other, and so that every crate's error
//! type can wrap the same [`CheckError`].
//!
//! - [`check`]: the parameter and input checks (`invalid`, `check_len`,
//!   `check_matrix`, …) returning a [`CheckError`] with the numbers in it.
//! - [`kmeans`]: Lloyd k-means with random, KKZ or given centres
//!   ([`KMeans`], ALGORITHMS.md §4.1).
//! - [`knn`]: exact Euclidean k-nearest-neighbour search ([`ExactKnn`]), equal
//!   to brute force bit for bit, ties to the lower row index.
//!
//! Matrices are row-major `n × d` slices (`&[f64]` of length n·d, one row per
//! window). Randomised steps take a seed; with it fixed the result is the same
//! bit for bit whatever the number of rayon threads ([`par::CHUNK_ROWS`]).
//!
//! ```
//! use terrain_math::{ExactKnn, KMeans, KMeansInit, KMeansParams, KnnSearch};
//! let x = [0.0, 0.1, 0.2, 5.0, 5.1, 5.2];
//! let km = KMeans::fit(&x, 1, &KMeansParams::new(2).with_init(KMeansInit::Kkz))?;
//! assert_eq!(km.counts(), vec![3, 3]);
//! let knn = ExactKnn::new(&x, 1, KnnSearch::Auto)?;
//! let mut scratch = vec![0.0; knn.scratch_len(2)];
//! knn.nearest(&[5.06], 2, &mut scratch)?;
//! let nearest: Vec<u32> = scratch[2..4].iter().map(|&p| knn.order()[p as usize]).collect();
//! assert_eq!(nearest, vec![4, 3]);
//! # Ok::<(), terrain_math::MathError>(())
//! ```

#![deny(missing_docs)]

pub mod check;
mod error;
pub mod kmeans;
pub mod knn;
pub mod par;

pub use check::CheckError;
pub use error::MathError;
pub use kmeans::{KMeans, KMeansInit, KMeansParams, kkz_seeds};
pub use knn::{ExactKnn, KD_TREE_MAX_DIM, KnnSearch};
