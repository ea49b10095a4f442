//! [`SampleChecker`]: the checks every IMU sample passes before it is framed
//! (DESIGN.md "The streaming path"), and their fault counters.
//!
//! The daemon, `--replay` and every batch tool (`features`, `train`, the
//! data sets of the experiments) run these same checks in front of the
//! framer ([`CheckedFeatureStream`](crate::CheckedFeatureStream)), so that
//! one input file is cut into the same windows by all of them.
//!
//! In order, for each sample:
//!
//! 1. **Sequence** ([`RawSample::seq`], when the source numbers its samples):
//!    a jump counts the missing samples (`seq_lost`, lost before ingest); a
//!    step back is a restarted publisher and only resynchronises. Never
//!    rejects.
//! 2. **Flags**: a part the model uses (accelerations for `ax…az`, `amag`;
//!    angular rates for `gx…gz`) without its valid bit → `invalid_flags`,
//!    rejected.
//! 3. **Values**: a NaN or infinite value in a used part → `non_finite`,
//!    rejected. Parts the model does not use are not looked at.
//! 4. **Time range**: a timestamp at or beyond [`TIMESTAMP_LIMIT_NS`] (the
//!    largest `builtin_interfaces/Time` of a ROS stamp, int32 s + ns, early
//!    2038) → `time_out_of_range`, rejected. A recording cannot carry it as
//!    it came, so the recorder writes it as the largest stamp, which is
//!    rejected here too: live and replay count the same fault.
//! 5. **Time**, against the last accepted sample: the same timestamp →
//!    `duplicate`, rejected; an earlier one → `time_backwards`, rejected,
//!    unless it is the [`CheckOptions::resync_after`]-th in a row: then the
//!    source has a new clock (a restarted publisher replaying from zero) and
//!    the sample is accepted, so the framer starts afresh on the new time base
//!    instead of rejecting the source forever. A step longer than the gap
//!    tolerance → `gap` (accepted; the framer restarts its window).
//! 6. **Rate**: the mean of [`CheckOptions::drift_samples`] gap-free intervals
//!    deviating from the model's period by more than the tolerance →
//!    `rate_drift` (accepted).
//!
//! Any rejection or drift marks the next estimate degraded. The checks
//! depend only on the samples' contents and order, so replaying a recording
//! (which keeps the arrival order, faulty samples included) repeats them
//! exactly. Nothing here allocates.

use std::iter::Sum;
use std::ops::AddAssign;

use crate::channel::{Channel, ImuReading};
use crate::error::{DspError, invalid};
use crate::features::FeatureConfig;

/// Timestamps at or beyond this are rejected ([`Fault::TimeOutOfRange`]):
/// the largest ROS stamp (`sec = i32::MAX`, `nanosec = 999_999_999`), ns.
/// It is reserved as the recorded form of every out-of-range timestamp, so
/// the sample is rejected again when a recording is replayed.
pub const TIMESTAMP_LIMIT_NS: u64 = i32::MAX as u64 * 1_000_000_000 + 999_999_999;

/// Default of [`CheckOptions::drift_tolerance`].
pub const DEFAULT_DRIFT_TOLERANCE: f64 = 0.05;
/// Default of [`CheckOptions::drift_samples`].
pub const DEFAULT_DRIFT_SAMPLES: u32 = 500;
/// Default of [`CheckOptions::resync_after`].
pub const DEFAULT_RESYNC_AFTER: u32 = 8;

/// The options of the checks that the model's features do not imply.
///
/// | field | default | rule checked by [`CheckOptions::validate`] |
/// |---|---|---|
/// | `drift_tolerance` | [`DEFAULT_DRIFT_TOLERANCE`] = 0.05 | finite, in (0, 1) |
/// | `drift_samples` | [`DEFAULT_DRIFT_SAMPLES`] = 500 | 10 ..= 1 000 000 |
/// | `resync_after` | [`DEFAULT_RESYNC_AFTER`] = 8 | 1 ..= 1 000 000 |
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckOptions {
    /// Largest relative deviation of the measured sample period from the
    /// model's before `rate_drift` counts.
    pub drift_tolerance: f64,
    /// Gap-free sample intervals averaged per drift check.
    pub drift_samples: u32,
    /// Consecutive samples earlier than the last accepted one after which
    /// their clock is taken as a new time base (a restarted publisher);
    /// before that they are rejected.
    pub resync_after: u32,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            drift_tolerance: DEFAULT_DRIFT_TOLERANCE,
            drift_samples: DEFAULT_DRIFT_SAMPLES,
            resync_after: DEFAULT_RESYNC_AFTER,
        }
    }
}

impl CheckOptions {
    /// Checks every field; the error names the first one out of range.
    pub fn validate(&self) -> Result<(), DspError> {
        let t = self.drift_tolerance;
        if !(t.is_finite() && t > 0.0 && t < 1.0) {
            return Err(invalid("drift_tolerance", t, "must be in (0, 1)"));
        }
        if !(10..=1_000_000).contains(&self.drift_samples) {
            return Err(invalid(
                "drift_samples",
                self.drift_samples,
                "must be in 10..=1000000",
            ));
        }
        if !(1..=1_000_000).contains(&self.resync_after) {
            return Err(invalid(
                "resync_after",
                self.resync_after,
                "must be in 1..=1000000",
            ));
        }
        Ok(())
    }
}

/// Parameters of a [`SampleChecker`]: the model's features and the
/// [`CheckOptions`].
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
    /// See [`CheckOptions::drift_tolerance`].
    pub drift_tolerance: f64,
    /// See [`CheckOptions::drift_samples`].
    pub drift_samples: u32,
    /// See [`CheckOptions::resync_after`].
    pub resync_after: u32,
}

impl CheckParams {
    /// The checks for a model's features.
    pub fn new(features: &FeatureConfig, options: &CheckOptions) -> Self {
        let framer = features.framer_params();
        let uses = |cs: &[Channel]| features.channels.iter().any(|c| cs.contains(c));
        CheckParams {
            period_ns: framer.period_ns(),
            // The framer's own rule (truncation), so both agree on every gap.
            max_dt_ns: (framer.gap_tolerance * framer.period_ns()) as u64,
            needs_accel: uses(&[Channel::Ax, Channel::Ay, Channel::Az, Channel::Amag]),
            needs_gyro: uses(&[Channel::Gx, Channel::Gy, Channel::Gz]),
            drift_tolerance: options.drift_tolerance,
            drift_samples: options.drift_samples,
            resync_after: options.resync_after,
        }
    }
}

/// One sample as it arrives, before the checks: the reading, its sequence
/// number and which parts the source marks valid (the `ImuSample` of
/// DESIGN.md without the IPC types).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RawSample {
    /// The values and the time.
    pub reading: ImuReading,
    /// The source's sequence number, if it numbers its samples.
    pub seq: Option<u64>,
    /// The accelerations are valid.
    pub accel_valid: bool,
    /// The angular rates are valid.
    pub gyro_valid: bool,
}

impl From<ImuReading> for RawSample {
    /// A reading without a sequence number, every part valid.
    fn from(reading: ImuReading) -> Self {
        RawSample {
            reading,
            seq: None,
            accel_valid: true,
            gyro_valid: true,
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
    /// At or beyond [`TIMESTAMP_LIMIT_NS`] (a ROS stamp cannot carry it).
    TimeOutOfRange,
}

impl std::fmt::Display for Fault {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Fault::InvalidFlags => "a used part lacks its valid flag",
            Fault::NonFinite => "a used value is NaN or infinite",
            Fault::Duplicate => "same timestamp as the previous sample",
            Fault::TimeBackwards => "timestamp earlier than the previous sample",
            Fault::TimeOutOfRange => "timestamp beyond the largest ROS stamp (int32 seconds)",
        })
    }
}

/// Counters of a [`SampleChecker`] (from its creation; never decrease).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SampleCounters {
    /// Samples checked.
    pub samples_in: u64,
    /// Samples accepted (passed to the framer).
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
    /// Rejected: timestamp at or beyond [`TIMESTAMP_LIMIT_NS`].
    pub time_out_of_range: u64,
}

impl SampleCounters {
    /// Samples rejected, for any reason.
    pub fn rejected(&self) -> u64 {
        self.samples_in - self.accepted
    }
}

/// Field by field: the counters of several checkers (one per run) as one.
impl AddAssign<&SampleCounters> for SampleCounters {
    fn add_assign(&mut self, c: &SampleCounters) {
        // Destructured without `..`: a new counter must be added here too.
        let SampleCounters {
            samples_in,
            accepted,
            non_finite,
            time_backwards,
            time_out_of_range,
            duplicate,
            gap,
            rate_drift,
            invalid_flags,
            seq_lost,
            seq_restarts,
            time_rebases,
        } = *c;
        self.samples_in += samples_in;
        self.accepted += accepted;
        self.non_finite += non_finite;
        self.time_backwards += time_backwards;
        self.time_out_of_range += time_out_of_range;
        self.duplicate += duplicate;
        self.gap += gap;
        self.rate_drift += rate_drift;
        self.invalid_flags += invalid_flags;
        self.seq_lost += seq_lost;
        self.seq_restarts += seq_restarts;
        self.time_rebases += time_rebases;
    }
}

/// The field-by-field total ([`AddAssign`]).
impl<'a> Sum<&'a SampleCounters> for SampleCounters {
    fn sum<I: Iterator<Item = &'a SampleCounters>>(iter: I) -> Self {
        let mut total = SampleCounters::default();
        for c in iter {
            total += c;
        }
        total
    }
}

/// What [`SampleChecker::check`] decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Pass the sample to the framer.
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
    counters: SampleCounters,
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
            counters: SampleCounters::default(),
        }
    }

    /// The parameters.
    pub fn params(&self) -> &CheckParams {
        &self.params
    }

    /// Counters so far.
    pub fn counters(&self) -> SampleCounters {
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

    /// Forgets the last time, sequence number and drift block (a new
    /// source); the counters are kept.
    pub fn restart(&mut self) {
        self.last_t = None;
        self.last_seq = None;
        self.backwards_run = 0;
        self.restart_drift();
        self.degraded = false;
    }

    /// Checks one sample.
    #[inline]
    pub fn check(&mut self, s: &RawSample) -> Verdict {
        let c = &mut self.counters;
        c.samples_in += 1;
        if let Some(seq) = s.seq {
            if let Some(prev) = self.last_seq {
                if seq > prev {
                    c.seq_lost += seq - prev - 1;
                } else {
                    c.seq_restarts += 1;
                }
            }
            self.last_seq = Some(seq);
        }

        let p = &self.params;
        let r = &s.reading;
        if (p.needs_accel && !s.accel_valid) || (p.needs_gyro && !s.gyro_valid) {
            c.invalid_flags += 1;
            return self.reject(Fault::InvalidFlags);
        }
        let finite = |v: &[f64; 3]| v.iter().all(|x| x.is_finite());
        if (p.needs_accel && !finite(&r.accel)) || (p.needs_gyro && !finite(&r.gyro)) {
            c.non_finite += 1;
            return self.reject(Fault::NonFinite);
        }
        let t = r.timestamp_ns;
        if t >= TIMESTAMP_LIMIT_NS {
            c.time_out_of_range += 1;
            return self.reject(Fault::TimeOutOfRange);
        }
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
    use super::*;

    #[test]
    fn counters_add_field_by_field() {
        // Every field distinct, so that a field added into another shows.
        let a = SampleCounters {
            samples_in: 100,
            accepted: 90,
            non_finite: 1,
            time_backwards: 2,
            time_out_of_range: 12,
            duplicate: 3,
            gap: 4,
            rate_drift: 5,
            invalid_flags: 6,
            seq_lost: 7,
            seq_restarts: 8,
            time_rebases: 9,
        };
        let b = SampleCounters {
            samples_in: 1000,
            accepted: 800,
            non_finite: 10,
            time_backwards: 20,
            time_out_of_range: 120,
            duplicate: 30,
            gap: 40,
            rate_drift: 50,
            invalid_flags: 60,
            seq_lost: 70,
            seq_restarts: 80,
            time_rebases: 90,
        };
        let want = SampleCounters {
            samples_in: 1100,
            accepted: 890,
            non_finite: 11,
            time_backwards: 22,
            time_out_of_range: 132,
            duplicate: 33,
            gap: 44,
            rate_drift: 55,
            invalid_flags: 66,
            seq_lost: 77,
            seq_restarts: 88,
            time_rebases: 99,
        };
        let mut t = a;
        t += &b;
        assert_eq!(t, want);
        assert_eq!([a, b].iter().sum::<SampleCounters>(), want);
        assert_eq!(want.rejected(), 210);
        assert_eq!(
            std::iter::empty::<&SampleCounters>().sum::<SampleCounters>(),
            SampleCounters::default()
        );
    }

    const P: u64 = 10_000_000;

    fn checker() -> SampleChecker {
        let features = FeatureConfig::default(); // az, 100 Hz
        SampleChecker::new(CheckParams::new(
            &features,
            &CheckOptions {
                drift_samples: 10,
                resync_after: 3,
                ..CheckOptions::default()
            },
        ))
    }

    #[test]
    fn a_timestamp_no_ros_stamp_can_carry_is_rejected_and_leaves_the_clock() {
        let mut c = checker();
        assert_eq!(c.check(&s(0, P)), Verdict::Accept);
        for t in [1 << 63, u64::MAX, TIMESTAMP_LIMIT_NS] {
            assert_eq!(c.check(&s(1, t)), Verdict::Reject(Fault::TimeOutOfRange));
            assert!(c.take_degraded());
        }
        // The last accepted time is unchanged: the next sample is a normal step.
        assert_eq!(c.check(&s(2, 2 * P)), Verdict::Accept);
        assert_eq!(c.check(&s(3, TIMESTAMP_LIMIT_NS - 1)), Verdict::Accept);
        let k = c.counters();
        assert_eq!(
            (k.time_out_of_range, k.time_backwards, k.rejected()),
            (3, 0, 3)
        );
        assert_eq!(
            k.gap, 1,
            "the largest stamp itself is still accepted after a gap"
        );
    }

    fn s(i: u64, t: u64) -> RawSample {
        RawSample {
            seq: Some(i),
            ..RawSample::from(ImuReading {
                timestamp_ns: t,
                accel: [0.0, 0.0, 9.81],
                gyro: [0.0; 3],
            })
        }
    }

    #[test]
    fn clean_stream_is_accepted() {
        let mut c = checker();
        for i in 0..100 {
            assert_eq!(c.check(&s(i, i * P)), Verdict::Accept);
        }
        assert_eq!(
            c.counters(),
            SampleCounters {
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
        nan.reading.accel[2] = f64::NAN;
        assert_eq!(c.check(&nan), Verdict::Reject(Fault::NonFinite));
        assert!(c.take_degraded());
        // NaN in a part the model does not use is ignored.
        let mut gyro_nan = s(2, 2 * P);
        gyro_nan.reading.gyro[0] = f64::INFINITY;
        assert_eq!(c.check(&gyro_nan), Verdict::Accept);
        let mut no_accel = s(3, 3 * P);
        no_accel.accel_valid = false;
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
        assert_eq!(n.rejected(), 4);
    }

    #[test]
    fn samples_without_seq_skip_the_sequence_check() {
        let mut c = checker();
        for i in [5u64, 0, 9] {
            let r = RawSample {
                seq: None,
                ..s(i, (10 - i) * P)
            };
            c.check(&r);
        }
        c.check(&s(3, 20 * P));
        let n = c.counters();
        assert_eq!((n.seq_lost, n.seq_restarts), (0, 0));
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
    fn restart_forgets_the_clock_but_keeps_the_counts() {
        let mut c = checker();
        c.check(&s(0, 100 * P));
        c.restart();
        assert_eq!(c.check(&s(0, 0)), Verdict::Accept);
        assert_eq!(c.counters().accepted, 2);
        assert_eq!(c.counters().time_backwards, 0);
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
        let mut c = SampleChecker::new(CheckParams::new(&features, &CheckOptions::default()));
        let mut x = s(0, 0);
        x.reading.accel = [f64::NAN; 3];
        x.accel_valid = false;
        assert_eq!(c.check(&x), Verdict::Accept);
        let mut y = s(1, P);
        y.gyro_valid = false;
        assert_eq!(c.check(&y), Verdict::Reject(Fault::InvalidFlags));
    }

    #[test]
    fn options_are_validated() {
        CheckOptions::default().validate().unwrap();
        let cases = [
            (
                CheckOptions {
                    drift_tolerance: 0.0,
                    ..CheckOptions::default()
                },
                "drift_tolerance",
            ),
            (
                CheckOptions {
                    drift_tolerance: f64::NAN,
                    ..CheckOptions::default()
                },
                "drift_tolerance",
            ),
            (
                CheckOptions {
                    drift_samples: 9,
                    ..CheckOptions::default()
                },
                "drift_samples",
            ),
            (
                CheckOptions {
                    resync_after: 0,
                    ..CheckOptions::default()
                },
                "resync_after",
            ),
        ];
        for (o, field) in cases {
            match o.validate() {
                Err(DspError::Check(terrain_math::CheckError::InvalidParam {
                    field: f, ..
                })) => assert_eq!(f, field),
                other => panic!("{o:?} gave {other:?}"),
            }
        }
    }
}
