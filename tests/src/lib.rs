//! Workspace integration tests live in `tests/tests/`; this library holds what
//! they share.

use std::path::PathBuf;

/// The workspace root (the parent of this package's folder).
pub fn workspace_root() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.parent().map_or(here.clone(), PathBuf::from)
}

/// The bundled BorealTC subset, `data/borealtc-mini`.
pub fn bundled_borealtc() -> PathBuf {
    workspace_root().join("data/borealtc-mini")
}
