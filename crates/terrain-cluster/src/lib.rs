//! Temporally coherent clustering of logged drives (dissertation chapters 6–9).

#![deny(missing_docs)]
