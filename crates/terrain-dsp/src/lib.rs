//! Window features of IMU vibration for terrain discrimination.
//!
//! The chain (ALGORITHMS.md §1) is: a [`Framer`] cuts the sample stream into
//! windows of M samples (default 128, hop 100 at 100 Hz: one window per second);
//! per channel, an [`AmplitudeSpectrum`] gives the DAS `|G_n|`, `n = 0..M/2`
//! (no window function, no 1/M scaling; bin `n` is `n·fs/M` Hz), from which
//! [`LogBinning`] (LB, 6 bin means), [`LowEnergy`] (LE m) are taken, or the
//! [`LowDimensionalDescriptor`] (LD) is computed on the raw window. A
//! [`FeatureExtractor`] stacks one descriptor over several channels into named
//! columns (`az.lb0 … az.lb5, ax.lb0 …`); [`FeatureStream`] joins framer and
//! extractor for the streaming path. In front of it, the [`SampleChecker`]
//! rejects and counts duplicate, backward and non-finite samples;
//! [`CheckedFeatureStream`] (checks + framer + features) is the front end that
//! the engine and the batch windowing of data sets share, so that both cut
//! the same windows. Wheel-service readings ([`WheelReading`]) go into the
//! same stream's [`WheelTrack`]; with [`FeatureConfig::wheel`] set, the
//! [`wheel_features`](mod@wheel_features) of each window's readings follow its IMU columns. [`ZScore`] and [`Pca`] are fitted on batches and applied
//! per row.
//!
//! Units: time in ns, accelerations in m/s² (gravity included, z up), angular
//! rates in rad/s, sample rate in Hz. Amplitudes carry the units of the channel
//! times samples (no 1/M).
//!
//! The planned stages do not allocate after construction; [`oracle`] holds the
//! slow reference implementations the tests compare against.
//!
//! ```
//! use terrain_dsp::{Channel, FeatureConfig, FeatureKind, FeatureStream, ImuReading};
//! let config = FeatureConfig {
//!     channels: vec![Channel::Az, Channel::Ax],
//!     features: FeatureKind::Lb,
//!     ..FeatureConfig::default()
//! };
//! assert_eq!(config.column_names()[6], "ax.lb0");
//! let mut stream = FeatureStream::new(config)?;
//! for i in 0..128u64 {
//!     let z = 9.81 + (i as f64 * 0.3).sin();
//!     let r = ImuReading { timestamp_ns: i * 10_000_000, accel: [0.0, 0.0, z], gyro: [0.0; 3] };
//!     if stream.push(&r)?.window_ready {
//!         assert_eq!(stream.features().len(), 12);
//!     }
//! }
//! # Ok::<(), terrain_dsp::DspError>(())
//! ```

#![deny(missing_docs)]

mod amplitude_spectrum;
mod channel;
mod checked_stream;
mod error;
mod feature_file;
mod features;
mod framer;
mod gaussian;
mod log_binning;
mod log_compression;
pub mod log_space;
mod low_dimensional;
mod low_energy;
pub mod oracle;
mod pca;
mod sample_checks;
pub mod wheel_features;
mod wheel_track;
mod zscore;

pub use amplitude_spectrum::AmplitudeSpectrum;
pub use channel::{Channel, ImuReading};
pub use checked_stream::{CheckedFeatureStream, CheckedPush};
pub use error::DspError;
pub use features::{FeatureConfig, FeatureExtractor, FeatureKind, FeatureStream, LD_COMPRESSED};
pub use framer::{Framer, FramerParams, PushOutcome, ResetReason};
pub use gaussian::{DEFAULT_RIDGE, Gaussian};
pub use log_binning::LogBinning;
pub use log_compression::{Compression, DEFAULT_LOG_FLOOR, DcBin};
pub use low_dimensional::{LD_LEN, LD_NAMES, LowDimensionalDescriptor};
pub use low_energy::LowEnergy;
pub use pca::Pca;
pub use sample_checks::{
    CheckOptions, CheckParams, DEFAULT_DRIFT_SAMPLES, DEFAULT_DRIFT_TOLERANCE,
    DEFAULT_RESYNC_AFTER, Fault, RawSample, SampleChecker, SampleCounters, TIMESTAMP_LIMIT_NS,
    Verdict,
};
pub use terrain_math::CheckError;
pub use wheel_features::{
    DEFAULT_MAX_AGE_MS, WHEEL_FEATURE_LEN, WHEEL_FEATURE_NAMES, WheelFeatureParams, WheelWindow,
    wheel_features,
};
pub use wheel_track::{
    MAX_WHEELS, WHEEL_EFFORT_VALID, WHEEL_VELOCITY_VALID, WheelCounters, WheelFault, WheelReading,
    WheelTrack,
};
pub use zscore::{ZScore, ZScoreParams};
