//! The classifiers of the dissertation's chapters 4–5, one module each
//! (ALGORITHMS.md §2).

pub mod ferns;
pub mod forest;
pub mod gmm;
pub mod knn;
pub mod mlp;
pub mod pnn;
pub mod svm;
mod vote;
