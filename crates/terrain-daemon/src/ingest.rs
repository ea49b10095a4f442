//! [`SampleChecker`]: the checks every IMU sample passes before the engine
//! (DESIGN.md "The streaming path"), and the fault counters of `Status`.
//!
//! In order, for each sample:
//!
//! 1. **Sequence** (`ImuSample::seq`): a jump counts the missing samples
//!    (`seq_lost`, lost before ingest); a step back is a restarted publisher
//!    and only resynchronises. Never rejects.
//! 2. **Flags**: a part the model uses (accelerations for `ax…az`, `amag`;
//!    angular rates for `gx…gz`) without its valid bit → `invalid_flags`, rejected.
//! 3. **Values**: a NaN or infinite value in a used part → `non_finite`, rejected.
//!    Parts the model does not use are not looked at.
//! 4. **Time**, against the last accepted sample: the same timestamp →
//!    `duplicate`, rejected; an earlier one → `time_backwards`, rejected,
//!    unless it is the [`CheckParams::resync_after`]-th in a row: then the
//!    source has a new clock (a restarted publisher replaying from zero) and
//!    the sample is accepted, so the engine starts afresh on the new time base
//!    instead of rejecting the source forever. A step longer than the gap
//!    tolerance → `gap` (accepted; the engine's framer restarts its window).
//! 5. **Rate**: the mean of [`CheckParams::drift_samples`] gap-free intervals
//!    deviating from the model's period by more than the tolerance →
//!    `rate_drift` (accepted).
//!
//! Any rejection or drift marks the next estimate degraded. The checks
//! depend only on the samples' contents and order, so replaying a recording
//! (which keeps the arrival order, faulty samples included) repeats them
//! exactly. Nothing here allocates.

use terrain_dsp::{Channel, FeatureConfig};
use terrain_msgs::ImuSample;

use crate::config::IngestConfig;

/// Parameters of a [`SampleChecker`], from the model's features and the
/// ingest configuration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckParams {
    /// Nominal sample period, ns.
    pub period_ns: f64,
    /// Largest step that is not a gap, ns (the framer's rule).
    pub max_dt_ns: u64,
    /// The model uses accelerations.
    pub needs_accel: bool,
    /// The model uses angular rates.
    pub needs_gyro: bool,
    /// See [`IngestConfig::drift_tolerance`].
    pub drift_tolerance: f64,
    /// See [`IngestConfig::drift_samples`].
    pub drift_samples: u32,
    /// See [`IngestConfig::resync_after`].
    pub resync_after: u32,
}

impl CheckParams {
    /// The checks for a model's features.
    pub fn new(features: &FeatureConfig, ingest: &IngestConfig) -> Self {
        let framer = features.framer_params();
        let uses = |cs: &[Channel]| features.channels.iter().any(|c| cs.contains(c));
        CheckParams {
            period_ns: framer.period_ns(),
            // The framer's own rule (truncation), so both agree on every gap.
            max_dt_ns: (framer.gap_tolerance * framer.period_ns()) as u64,
            needs_accel: uses(&[Channel::Ax, Channel::Ay, Channel::Az, Channel::Amag]),
            needs_gyro: uses(&[Channel::Gx, Channel::Gy, Channel::Gz]),
            drift_tolerance: ingest.drift_tolerance,
            drift_samples: ingest.drift_samples,
            resync_after: ingest.resync_after,
        }
    }
}

/// Why a sample was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Fault {
    /// A used part lacks its valid flag.
    InvalidFlags,
    /// A used value is NaN or infinite.
    NonFinite,
    /// Same timestamp as the last accepted sample.
    Duplicate,
    /// Earlier than the last accepted sample.
    TimeBackwards,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Fault::InvalidFlags => "a used part lacks its valid flag",
            Fault::NonFinite => "a used value is NaN or infinite",
            Fault::Duplicate => "same timestamp as the previous sample",
            Fault::TimeBackwards => "timestamp earlier than the previous sample",
        })
    }
}

/// Counters of a [`SampleChecker`] (from its creation; never decrease).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IngestCounters {
    /// Samples checked.
    pub samples_in: u64,
    /// Samples accepted (passed to the engine).
    pub accepted: u64,
    /// Rejected: NaN or infinite value.
    pub non_finite: u64,
    /// Timestamps earlier than the last accepted one (rejected, or a new time base).
    pub time_backwards: u64,
    /// Rejected: same timestamp as the last accepted one.
    pub duplicate: u64,
    /// Steps longer than the gap tolerance.
    pub gap: u64,
    /// Drift checks that failed.
    pub rate_drift: u64,
    /// Rejected: a used part without its valid flag.
    pub invalid_flags: u64,
    /// Samples missing according to `seq`.
    pub seq_lost: u64,
    /// `seq` went back (a restarted publisher).
    pub seq_restarts: u64,
    /// New time bases taken (see the module docs).
    pub time_rebases: u64,
}

/// What [`SampleChecker::check`] decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Pass the sample to the engine.
    Accept,
    /// Drop it, for this reason.
    Reject(Fault),
}

/// The per-sample checks; see the module docs.
#[derive(Debug, Clone)]
pub struct SampleChecker {
    params: CheckParams,
    last_t: Option<u64>,
    last_seq: Option<u64>,
    backwards_run: u32,
    drift_sum_ns: u64,
    drift_n: u32,
    degraded: bool,
    counters: IngestCounters,
}

impl SampleChecker {
    /// A checker with nothing seen yet.
    pub fn new(params: CheckParams) -> Self {
        SampleChecker {
            params,
            last_t: None,
            last_seq: None,
            backwards_run: 0,
            drift_sum_ns: 0,
            drift_n: 0,
            degraded: false,
            counters: IngestCounters::default(),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &CheckParams {
        &self.params
    }

    /// Counters so far.
    pub fn counters(&self) -> IngestCounters {
        self.counters
    }

    /// Whether input was degraded (a rejection or drift) since the last
    /// [`Self::take_degraded`].
    pub fn degraded(&self) -> bool {
        self.degraded
    }

    /// Returns and clears the degraded mark.
    pub fn take_degraded(&mut self) -> bool {
        std::mem::take(&mut self.degraded)
    }

    /// Checks one sample.
    #[inline]
    pub fn check(&mut self, s: &ImuSample) -> Verdict {
        let c = &mut self.counters;
        c.samples_in += 1;
        if let Some(prev) = self.last_seq {
            if s.seq > prev {
                c.seq_lost += s.seq - prev - 1;
            } else {
                c.seq_restarts += 1;
            }
        }
        self.last_seq = Some(s.seq);

        let p = &self.params;
        if (p.needs_accel && !s.accel_valid()) || (p.needs_gyro && !s.gyro_valid()) {
            c.invalid_flags += 1;
            return self.reject(Fault::InvalidFlags);
        }
        let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
        if (p.needs_accel && !finite(&s.accel)) || (p.needs_gyro && !finite(&s.gyro)) {
            c.non_finite += 1;
            return self.reject(Fault::NonFinite);
        }
        let t = s.timestamp_ns;
        if let Some(prev) = self.last_t {
            if t == prev {
                c.duplicate += 1;
                return self.reject(Fault::Duplicate);
            }
            if t < prev {
                c.time_backwards += 1;
                self.backwards_run += 1;
                if self.backwards_run < p.resync_after {
                    return self.reject(Fault::TimeBackwards);
                }
                c.time_rebases += 1;
                self.backwards_run = 0;
                self.restart_drift();
                self.degraded = true;
            } else {
                self.backwards_run = 0;
                let dt = t - prev;
                if dt > p.max_dt_ns {
                    c.gap += 1;
                    self.restart_drift();
                } else {
                    self.drift_sum_ns += dt;
                    self.drift_n += 1;
                    if self.drift_n >= p.drift_samples {
                        let mean = self.drift_sum_ns as f64 / f64::from(self.drift_n);
                        if (mean / p.period_ns - 1.0).abs() > p.drift_tolerance {
                            self.counters.rate_drift += 1;
                            self.degraded = true;
                        }
                        self.restart_drift();
                    }
                }
            }
        }
        self.last_t = Some(t);
        self.counters.accepted += 1;
        Verdict::Accept
    }

    fn restart_drift(&mut self) {
        self.drift_sum_ns = 0;
        self.drift_n = 0;
    }

    fn reject(&mut self, fault: Fault) -> Verdict {
        self.degraded = true;
        Verdict::Reject(fault)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    const P: u64 = 10_000_000;

    fn checker() -> SampleChecker {
        let features = FeatureConfig::default(); // az, 100 Hz
        SampleChecker::new(CheckParams::new(
            &features,
            &IngestConfig {
                drift_samples: 10,
                resync_after: 3,
                ..IngestConfig::default()
            },
        ))
    }

    fn s(i: u64, t: u64) -> ImuSample {
        ImuSample::new(t, i, [0.0, 0.0, 9.81], [0.0; 3])
    }

    #[test]
    fn clean_stream_is_accepted() {
        let mut c = checker();
        for i in 0..100 {
            assert_eq!(c.check(&s(i, i * P)), Verdict::Accept);
        }
        let n = c.counters();
        assert_eq!((n.samples_in, n.accepted), (100, 100));
        assert_eq!(
            n,
            IngestCounters {
                samples_in: 100,
                accepted: 100,
                ..Default::default()
            }
        );
        assert!(!c.degraded());
    }

    #[test]
    fn each_fault_is_counted_and_degrades() {
        let mut c = checker();
        assert_eq!(c.check(&s(0, 0)), Verdict::Accept);
        let mut nan = s(1, P);
        nan.accel[2] = f64::NAN;
        assert_eq!(c.check(&nan), Verdict::Reject(Fault::NonFinite));
        assert!(c.take_degraded());
        // NaN in a part the model does not use is ignored.
        let mut gyro_nan = s(2, 2 * P);
        gyro_nan.gyro[0] = f64::INFINITY;
        assert_eq!(c.check(&gyro_nan), Verdict::Accept);
        let mut no_accel = s(3, 3 * P);
        no_accel.flags = ImuSample::GYRO_VALID;
        assert_eq!(c.check(&no_accel), Verdict::Reject(Fault::InvalidFlags));
        assert_eq!(c.check(&s(4, 2 * P)), Verdict::Reject(Fault::Duplicate));
        assert_eq!(c.check(&s(5, P)), Verdict::Reject(Fault::TimeBackwards));
        // A gap (3 periods) is accepted and counted.
        assert_eq!(c.check(&s(9, 5 * P)), Verdict::Accept);
        let n = c.counters();
        assert_eq!(n.non_finite, 1);
        assert_eq!(n.invalid_flags, 1);
        assert_eq!(n.duplicate, 1);
        assert_eq!(n.time_backwards, 1);
        // 0 → 2P (the NaN at P was dropped) and 2P → 5P.
        assert_eq!(n.gap, 2);
        assert_eq!(n.seq_lost, 3);
        assert_eq!(n.accepted, 3);
        assert_eq!(n.samples_in, 7);
    }

    #[test]
    fn a_restarted_clock_becomes_the_new_time_base() {
        let mut c = checker();
        for i in 0..50 {
            c.check(&s(i, 1_000 * P + i * P));
        }
        // The publisher restarts: seq and time from zero.
        assert_eq!(c.check(&s(0, 0)), Verdict::Reject(Fault::TimeBackwards));
        assert_eq!(c.check(&s(1, P)), Verdict::Reject(Fault::TimeBackwards));
        assert_eq!(c.check(&s(2, 2 * P)), Verdict::Accept);
        assert_eq!(c.check(&s(3, 3 * P)), Verdict::Accept);
        let n = c.counters();
        assert_eq!(
            (n.time_backwards, n.time_rebases, n.seq_restarts),
            (3, 1, 1)
        );
        assert!(c.degraded());
    }

    #[test]
    fn rate_drift_is_found_over_gap_free_blocks() {
        let mut c = checker();
        // 8 % slow: 10.8 ms steps, within the 15 ms gap tolerance.
        for i in 0..31 {
            assert_eq!(c.check(&s(i, i * 10_800_000)), Verdict::Accept);
        }
        assert_eq!(c.counters().rate_drift, 3);
        let mut ok = checker();
        for i in 0..31 {
            ok.check(&s(i, i * 10_100_000));
        }
        assert_eq!(ok.counters().rate_drift, 0);
    }

    #[test]
    fn gyro_models_check_gyro() {
        let features = FeatureConfig {
            channels: vec![Channel::Gz],
            ..FeatureConfig::default()
        };
        let mut c = SampleChecker::new(CheckParams::new(&features, &IngestConfig::default()));
        let mut x = s(0, 0);
        x.accel = [f64::NAN; 3];
        x.flags = ImuSample::GYRO_VALID;
        assert_eq!(c.check(&x), Verdict::Accept);
        let mut y = s(1, P);
        y.flags = ImuSample::ACCEL_VALID;
        assert_eq!(c.check(&y), Verdict::Reject(Fault::InvalidFlags));
    }
}
