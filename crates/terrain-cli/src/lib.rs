//! What the command lines `terraind`, `terrain-cluster` and `terrain-lab`
//! share: the feature flags ([`FeatureOpts`] → `terrain_dsp::FeatureConfig`),
//! the progress display on stderr ([`Progress`]) and the choice flags of the
//! libraries as `clap::ValueEnum`s ([`choices`]), so that every binary spells
//! and checks them the same way.
//!
//! Only binaries depend on this crate: it links clap, indicatif and anyhow,
//! which no library of the workspace may. The choices of terrain-filter and
//! terrain-cluster are behind the features `filter` and `cluster`.

#![deny(missing_docs)]

pub mod choices;
mod feature_opts;
mod progress;

pub use feature_opts::{ChannelArg, FeatureDefaults, FeatureOpts, WheelArg, channels_of};
pub use progress::Progress;

use std::process::ExitCode;

/// The one place a binary turns its result into an exit code: 0 on success,
/// 1 with `PROGRAM: error: …` (the whole context chain) on stderr otherwise.
/// Usage errors never get here: clap exits with 2 while parsing.
pub fn exit_code(program: &str, result: anyhow::Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{program}: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
