//! The sample checks of ingest (DESIGN.md "The streaming path").
//!
//! The checks themselves live in `terrain-dsp` ([`SampleChecker`], module
//! `sample_checks`), below the daemon, because the batch tools run them too:
//! the engine puts them in front of its framer, so the daemon, `--replay`,
//! `features` and `train` cut the same windows from the same samples. This
//! module keeps their names for the daemon (the counters of `Status` are
//! [`IngestCounters`]) and translates the daemon's types: an iceoryx2
//! [`ImuSample`] into the [`RawSample`] the checks read, the
//! [`IngestConfig`] into [`CheckOptions`].

use terrain_msgs::{ImuSample, WheelState};

use crate::config::IngestConfig;

pub use terrain_dsp::{CheckOptions, CheckParams, Fault, RawSample, SampleChecker, Verdict};

/// Counters of the sample checks, as `Status` reports them.
pub type IngestCounters = terrain_dsp::SampleCounters;

/// The sample as the checks see it: values, time, `seq` and the valid flags.
#[inline]
pub fn raw_sample(s: &ImuSample) -> RawSample {
    RawSample {
        reading: terrain_dsp::ImuReading {
            timestamp_ns: s.timestamp_ns,
            accel: s.accel,
            gyro: s.gyro,
        },
        seq: Some(s.seq),
        accel_valid: s.accel_valid(),
        gyro_valid: s.gyro_valid(),
    }
}

/// The engine's form of a wheel-service reading (the same fields; `seq` is
/// the daemon's to check, the flags keep their bits).
#[inline]
pub fn wheel_reading(w: &WheelState) -> terrain_dsp::WheelReading {
    terrain_dsp::WheelReading {
        timestamp_ns: w.timestamp_ns,
        velocity: w.velocity,
        effort: w.effort,
        n_wheels: w.n_wheels,
        flags: w.flags,
    }
}

/// The wheel-service message of an engine reading (a batch input's, such as
/// a wheel CSV), with sequence number `seq`.
#[inline]
pub fn wheel_state(r: &terrain_dsp::WheelReading, seq: u64) -> WheelState {
    WheelState {
        timestamp_ns: r.timestamp_ns,
        seq,
        velocity: r.velocity,
        effort: r.effort,
        n_wheels: r.n_wheels,
        flags: r.flags,
    }
}

/// The check options of an ingest configuration.
pub fn check_options(ingest: &IngestConfig) -> CheckOptions {
    CheckOptions {
        drift_tolerance: ingest.drift_tolerance,
        drift_samples: ingest.drift_samples,
        resync_after: ingest.resync_after,
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use terrain_dsp::FeatureConfig;

    #[test]
    fn defaults_agree_with_the_checks() {
        assert_eq!(
            check_options(&IngestConfig::default()),
            CheckOptions::default()
        );
    }

    #[test]
    fn wheel_flags_mean_the_same_on_both_sides() {
        assert_eq!(
            WheelState::VELOCITY_VALID,
            terrain_dsp::WHEEL_VELOCITY_VALID
        );
        assert_eq!(WheelState::EFFORT_VALID, terrain_dsp::WHEEL_EFFORT_VALID);
        assert_eq!(terrain_msgs::MAX_WHEELS, terrain_dsp::MAX_WHEELS);
        let mut w = WheelState::two_sided(7, 3, [0.5, 0.25], [1.5, 2.5]);
        w.flags = WheelState::EFFORT_VALID;
        let r = wheel_reading(&w);
        assert_eq!(r.timestamp_ns, 7);
        assert_eq!(r.velocities(), &[0.5, 0.25]);
        assert_eq!(r.efforts(), &[1.5, 2.5]);
        assert_eq!(r.flags, terrain_dsp::WHEEL_EFFORT_VALID);
        assert!(!r.complete());
        assert_eq!(wheel_state(&r, 3), w);
        let borealtc = terrain_dsp::WheelReading::two_sided(5, [0.2, 0.3], [10.0, 9.0]);
        assert_eq!(wheel_reading(&wheel_state(&borealtc, 0)), borealtc);
    }

    #[test]
    fn flags_and_seq_reach_the_checks() {
        let mut c = SampleChecker::new(CheckParams::new(
            &FeatureConfig::default(),
            &check_options(&IngestConfig::default()),
        ));
        let s = |i: u64| ImuSample::new(i * 10_000_000, i, [0.0, 0.0, 9.81], [0.0; 3]);
        assert_eq!(c.check(&raw_sample(&s(0))), Verdict::Accept);
        let mut no_accel = s(1);
        no_accel.flags = ImuSample::GYRO_VALID;
        assert_eq!(
            c.check(&raw_sample(&no_accel)),
            Verdict::Reject(Fault::InvalidFlags)
        );
        assert_eq!(c.check(&raw_sample(&s(5))), Verdict::Accept);
        let n = c.counters();
        assert_eq!((n.seq_lost, n.invalid_flags, n.accepted), (3, 1, 2));
    }
}
