//! The classifiers of the dissertation's chapters 4–5, one module each
//! (ALGORITHMS.md §2).
