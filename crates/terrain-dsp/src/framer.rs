//! Streaming framer: cuts a stream of IMU readings into overlapping windows.
//!
//! ALGORITHMS.md §1.1: windows of M = 128 samples with a hop of 100 at 100 Hz
//! (28 samples overlap, one window per second). Window t of an uninterrupted
//! stream covers samples `[hop·t, hop·t + M)`.
//!
//! The framer keeps, per channel, a ring of `2·M` values in which every sample
//! is written twice (at `i` and `i + M`), so that the last `M` samples are always
//! one contiguous slice in time order: the window is handed out without a copy
//! and without allocation.
//!
//! A window never spans a discontinuity: a gap longer than the tolerance, a
//! timestamp that does not increase, or a non-finite value resets the framer,
//! and [`PushOutcome::reset`] says why. In the engine and the batch windowing
//! the sample checks run in front ([`CheckedFeatureStream`](crate::CheckedFeatureStream)):
//! they reject a duplicate or earlier timestamp and a non-finite value before
//! the framer sees it, so there the framer restarts only for a gap or a new
//! time base; its own rules keep a bare framer correct.

use crate::channel::{Channel, ImuReading};
use crate::error::{DspError, invalid};

/// Parameters of a [`Framer`]; see [`FramerParams::default`].
#[derive(Debug, Clone, PartialEq)]
pub struct FramerParams {
    /// Samples per window, M (default 128).
    pub window: usize,
    /// Samples between the starts of consecutive windows (default 100).
    pub hop: usize,
    /// Nominal sample rate in Hz (default 100).
    pub sample_rate_hz: f64,
    /// Channels framed together, in column order (default `[az]`, A3).
    pub channels: Vec<Channel>,
    /// A time step longer than `gap_tolerance` nominal periods is a gap
    /// (default 1.5: one missing sample at 100 Hz is a gap).
    pub gap_tolerance: f64,
}

impl Default for FramerParams {
    fn default() -> Self {
        FramerParams {
            window: 128,
            hop: 100,
            sample_rate_hz: 100.0,
            channels: vec![Channel::Az],
            gap_tolerance: 1.5,
        }
    }
}

impl FramerParams {
    /// The longest window, samples (docs/limits.md). The framer's rings hold
    /// `channels × 2·window` values, so this bounds what a model file or a
    /// flag can make it allocate (7 channels: 7 MB); 65 536 samples are
    /// 11 minutes at 100 Hz, far beyond any vibration window.
    pub const MAX_WINDOW: usize = 65_536;
    /// The longest hop, samples (as the window).
    pub const MAX_HOP: usize = 65_536;
    /// The lowest nominal sample rate, Hz.
    pub const MIN_SAMPLE_RATE_HZ: f64 = 1.0;
    /// The highest nominal sample rate, Hz (a period of 10 µs).
    pub const MAX_SAMPLE_RATE_HZ: f64 = 100_000.0;

    /// Checks every field; the error names the first one out of range.
    /// Nothing is allocated before this passes, so an absurd value in a model
    /// file is an error, not an allocation failure.
    pub fn validate(&self) -> Result<(), DspError> {
        // The reasons repeat the constants (they are `&'static str`); a unit
        // test keeps them equal.
        if !(2..=Self::MAX_WINDOW).contains(&self.window) {
            return Err(invalid(
                "window",
                self.window,
                "must be between 2 and 65536 samples",
            ));
        }
        if !(1..=Self::MAX_HOP).contains(&self.hop) {
            return Err(invalid(
                "hop",
                self.hop,
                "must be between 1 and 65536 samples",
            ));
        }
        if !(self.sample_rate_hz.is_finite()
            && (Self::MIN_SAMPLE_RATE_HZ..=Self::MAX_SAMPLE_RATE_HZ).contains(&self.sample_rate_hz))
        {
            return Err(invalid(
                "sample_rate_hz",
                self.sample_rate_hz,
                "must be between 1 and 100000 Hz",
            ));
        }
        if self.channels.is_empty() {
            return Err(invalid("channels", "[]", "at least one channel is needed"));
        }
        for (i, c) in self.channels.iter().enumerate() {
            if self.channels[..i].contains(c) {
                return Err(invalid("channels", c, "a channel is listed twice"));
            }
        }
        if !(self.gap_tolerance.is_finite() && self.gap_tolerance >= 1.0) {
            return Err(invalid(
                "gap_tolerance",
                self.gap_tolerance,
                "must be finite and at least 1.0 sample period",
            ));
        }
        Ok(())
    }

    /// The nominal sample period in nanoseconds.
    pub fn period_ns(&self) -> f64 {
        1e9 / self.sample_rate_hz
    }
}

/// Why the framer dropped its partial window.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum ResetReason {
    /// The time step exceeded the gap tolerance; the new sample starts a fresh window.
    Gap {
        /// The time step, ns.
        dt_ns: u64,
        /// The largest step that is not a gap, ns.
        max_dt_ns: u64,
    },
    /// The timestamp did not increase (equal or earlier); the new sample starts a
    /// fresh window on the new time base.
    TimeRegression {
        /// The previous sample's time, ns.
        previous_ns: u64,
        /// This sample's time, ns.
        current_ns: u64,
    },
    /// A framed channel was NaN or infinite; the sample was dropped.
    NonFinite {
        /// The channel.
        channel: Channel,
        /// Its value.
        value: f64,
    },
}

impl std::fmt::Display for ResetReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            ResetReason::Gap { dt_ns, max_dt_ns } => {
                write!(f, "gap of {dt_ns} ns (more than {max_dt_ns} ns)")
            }
            ResetReason::TimeRegression {
                previous_ns,
                current_ns,
            } => write!(f, "time went from {previous_ns} ns to {current_ns} ns"),
            ResetReason::NonFinite { channel, value } => {
                write!(f, "channel {channel} is {value}")
            }
        }
    }
}

/// What one [`Framer::push`] did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PushOutcome {
    /// The partial window was dropped before this sample, and why.
    pub reset: Option<ResetReason>,
    /// A complete window ends with this sample; read it with [`Framer::window`].
    pub window_ready: bool,
}

/// Streaming framer over one or more channels.
///
/// ```
/// use terrain_dsp::{Framer, FramerParams, ImuReading};
/// let mut framer = Framer::new(FramerParams::default())?;
/// let mut windows = 0;
/// for i in 0..1000u64 {
///     let r = ImuReading { timestamp_ns: i * 10_000_000, accel: [0.0, 0.0, 9.81], gyro: [0.0; 3] };
///     if framer.push(&r).window_ready {
///         assert_eq!(framer.window(0).len(), 128);
///         windows += 1;
///     }
/// }
/// assert_eq!(windows, (1000 - 128) / 100 + 1);
/// # Ok::<(), terrain_dsp::DspError>(())
/// ```
#[derive(Debug, Clone)]
pub struct Framer {
    params: FramerParams,
    max_dt_ns: u64,
    /// `channels × 2·window` values, each sample written twice.
    values: Vec<f64>,
    /// Timestamps, one ring of `window` entries.
    times: Vec<u64>,
    /// Next write position in `0..window`; after a push it is the oldest sample.
    pos: usize,
    /// Samples until the next window completes.
    until_window: usize,
    last_ns: Option<u64>,
    /// Every `push` call so far (dropped samples included).
    pushes: u64,
    resets: u64,
}

impl Framer {
    /// Plans a framer; allocates its rings once.
    pub fn new(params: FramerParams) -> Result<Self, DspError> {
        params.validate()?;
        let w = params.window;
        let n_ch = params.channels.len();
        // Truncation is fine: a step must exceed the tolerance to be a gap.
        let max_dt_ns = (params.gap_tolerance * params.period_ns()) as u64;
        Ok(Framer {
            max_dt_ns,
            values: vec![0.0; n_ch * 2 * w],
            times: vec![0; w],
            pos: 0,
            until_window: w,
            last_ns: None,
            pushes: 0,
            resets: 0,
            params,
        })
    }

    /// The parameters it was planned with.
    pub fn params(&self) -> &FramerParams {
        &self.params
    }

    /// Adds one reading. Never allocates.
    #[inline]
    pub fn push(&mut self, r: &ImuReading) -> PushOutcome {
        self.pushes += 1;
        let t = r.timestamp_ns;
        // Channels are distinct (validated), so at most Channel::ALL.len() values.
        let mut values = [0.0f64; Channel::ALL.len()];
        let n_ch = self.params.channels.len();
        for (v, &c) in values.iter_mut().zip(&self.params.channels) {
            *v = c.value(r);
            if !v.is_finite() {
                self.restart();
                // The reading is dropped, and the next finite one must not be
                // compared against a time from before the fault.
                self.last_ns = None;
                return PushOutcome {
                    reset: Some(ResetReason::NonFinite {
                        channel: c,
                        value: *v,
                    }),
                    window_ready: false,
                };
            }
        }
        let mut reset = None;
        if let Some(prev) = self.last_ns {
            if t <= prev {
                reset = Some(ResetReason::TimeRegression {
                    previous_ns: prev,
                    current_ns: t,
                });
            } else if t - prev > self.max_dt_ns {
                reset = Some(ResetReason::Gap {
                    dt_ns: t - prev,
                    max_dt_ns: self.max_dt_ns,
                });
            }
        }
        if reset.is_some() {
            self.restart();
        }
        self.last_ns = Some(t);

        let w = self.params.window;
        let pos = self.pos;
        for (ring, &v) in self.values.chunks_exact_mut(2 * w).zip(&values[..n_ch]) {
            ring[pos] = v;
            ring[pos + w] = v;
        }
        self.times[pos] = t;
        self.pos = if pos + 1 == w { 0 } else { pos + 1 };

        self.until_window -= 1;
        let window_ready = self.until_window == 0;
        if window_ready {
            self.until_window = self.params.hop;
        }
        PushOutcome {
            reset,
            window_ready,
        }
    }

    fn restart(&mut self) {
        self.until_window = self.params.window;
        self.resets += 1;
    }

    /// Drops the partial window, as after a gap (for example when the input source
    /// changes). The next reading starts a fresh window and is not compared with
    /// the last one's time.
    pub fn reset(&mut self) {
        self.restart();
        self.last_ns = None;
    }

    /// The latest window of channel `channel` (index into `params().channels`), in
    /// time order. Valid right after a push that returned `window_ready`; later
    /// pushes move it.
    ///
    /// # Panics
    /// If `channel` is out of range (a caller bug).
    #[inline]
    pub fn window(&self, channel: usize) -> &[f64] {
        let w = self.params.window;
        let base = channel * 2 * w;
        &self.values[base + self.pos..base + self.pos + w]
    }

    /// Time of the first sample of the latest window, ns.
    pub fn window_start_ns(&self) -> u64 {
        self.times[self.pos]
    }

    /// Time of the last sample of the latest window, ns.
    pub fn window_end_ns(&self) -> u64 {
        let w = self.params.window;
        self.times[(self.pos + w - 1) % w]
    }

    /// Index (counting every `push`, from 0) of the latest window's first sample.
    /// A window is always the last `window` pushes, because any dropped sample
    /// resets the framer.
    pub fn window_first_push(&self) -> u64 {
        self.pushes - self.params.window as u64
    }

    /// Number of resets so far (gaps, time regressions, non-finite samples, calls
    /// to [`Framer::reset`]).
    pub fn resets(&self) -> u64 {
        self.resets
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reading(i: u64, v: f64) -> ImuReading {
        ImuReading {
            timestamp_ns: i * 10_000_000,
            accel: [v, -v, v * 2.0],
            gyro: [0.0, 0.0, v],
        }
    }

    fn params(window: usize, hop: usize) -> FramerParams {
        FramerParams {
            window,
            hop,
            channels: vec![Channel::Az, Channel::Ax],
            ..FramerParams::default()
        }
    }

    #[test]
    fn windows_are_the_last_samples_in_order() {
        let mut f = Framer::new(params(8, 3)).unwrap();
        let mut starts = vec![];
        for i in 0..40u64 {
            let out = f.push(&reading(i, i as f64));
            assert!(out.reset.is_none());
            if out.window_ready {
                let first = f.window_first_push();
                starts.push(first);
                let expect: Vec<f64> = (first..first + 8).map(|j| j as f64).collect();
                assert_eq!(f.window(1), expect.as_slice());
                let expect_z: Vec<f64> = expect.iter().map(|v| v * 2.0).collect();
                assert_eq!(f.window(0), expect_z.as_slice());
                assert_eq!(f.window_start_ns(), first * 10_000_000);
                assert_eq!(f.window_end_ns(), (first + 7) * 10_000_000);
            }
        }
        let expect: Vec<u64> = (0..).map(|t| 3 * t).take_while(|s| s + 8 <= 40).collect();
        assert_eq!(starts, expect);
    }

    #[test]
    fn hop_longer_than_window_skips_samples() {
        let mut f = Framer::new(params(4, 6)).unwrap();
        let mut starts = vec![];
        for i in 0..30u64 {
            if f.push(&reading(i, i as f64)).window_ready {
                starts.push(f.window_first_push());
                assert_eq!(f.window(1)[0], f.window_first_push() as f64);
            }
        }
        assert_eq!(starts, vec![0, 6, 12, 18, 24]);
    }

    #[test]
    fn gap_resets_and_says_why() {
        let mut f = Framer::new(params(4, 2)).unwrap();
        for i in 0..5 {
            f.push(&reading(i, 1.0));
        }
        let out = f.push(&reading(7, 1.0));
        assert_eq!(
            out.reset,
            Some(ResetReason::Gap {
                dt_ns: 30_000_000,
                max_dt_ns: 15_000_000
            })
        );
        // The next window needs four fresh samples.
        assert!(!f.push(&reading(8, 1.0)).window_ready);
        assert!(!f.push(&reading(9, 1.0)).window_ready);
        assert!(f.push(&reading(10, 1.0)).window_ready);
        assert_eq!(f.window_start_ns(), 70_000_000);
        assert_eq!(f.resets(), 1);
    }

    #[test]
    fn one_missing_sample_is_a_gap_but_jitter_is_not() {
        let mut f = Framer::new(params(4, 2)).unwrap();
        f.push(&reading(0, 1.0));
        let jitter = ImuReading {
            timestamp_ns: 14_000_000,
            ..reading(0, 1.0)
        };
        assert!(f.push(&jitter).reset.is_none());
        let skip = ImuReading {
            timestamp_ns: 34_000_000,
            ..reading(0, 1.0)
        };
        assert!(matches!(f.push(&skip).reset, Some(ResetReason::Gap { .. })));
    }

    #[test]
    fn time_regression_and_duplicate_reset() {
        let mut f = Framer::new(params(4, 2)).unwrap();
        f.push(&reading(5, 1.0));
        let out = f.push(&reading(5, 1.0));
        assert_eq!(
            out.reset,
            Some(ResetReason::TimeRegression {
                previous_ns: 50_000_000,
                current_ns: 50_000_000
            })
        );
        let out = f.push(&reading(2, 1.0));
        assert!(matches!(
            out.reset,
            Some(ResetReason::TimeRegression { .. })
        ));
        // The regressed sample is the new time base.
        assert!(f.push(&reading(3, 1.0)).reset.is_none());
    }

    #[test]
    fn non_finite_drops_the_sample() {
        let mut f = Framer::new(params(4, 2)).unwrap();
        for i in 0..3 {
            f.push(&reading(i, 1.0));
        }
        let out = f.push(&reading(3, f64::NAN));
        assert!(matches!(
            out.reset,
            Some(ResetReason::NonFinite {
                channel: Channel::Az,
                ..
            })
        ));
        // The time after the fault is not a gap: the clock was cleared.
        let out = f.push(&reading(9, 1.0));
        assert!(out.reset.is_none());
        for i in 10..13 {
            f.push(&reading(i, i as f64));
        }
        assert_eq!(f.window(1), &[1.0, 10.0, 11.0, 12.0]);
        assert!(f.window(0).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn an_unframed_channel_may_be_nan() {
        let mut f = Framer::new(FramerParams {
            window: 2,
            hop: 1,
            ..FramerParams::default()
        })
        .unwrap();
        let mut r = reading(0, 1.0);
        r.gyro[0] = f64::NAN;
        assert!(f.push(&r).reset.is_none());
    }

    #[test]
    fn params_are_validated() {
        let bad = [
            FramerParams {
                window: 1,
                ..FramerParams::default()
            },
            FramerParams {
                hop: 0,
                ..FramerParams::default()
            },
            FramerParams {
                sample_rate_hz: 0.0,
                ..FramerParams::default()
            },
            FramerParams {
                sample_rate_hz: f64::NAN,
                ..FramerParams::default()
            },
            FramerParams {
                channels: vec![],
                ..FramerParams::default()
            },
            FramerParams {
                gap_tolerance: 0.5,
                ..FramerParams::default()
            },
            FramerParams {
                channels: vec![Channel::Gz, Channel::Az, Channel::Gz],
                ..FramerParams::default()
            },
        ];
        let fields = [
            "window",
            "hop",
            "sample_rate_hz",
            "sample_rate_hz",
            "channels",
            "gap_tolerance",
            "channels",
        ];
        assert_eq!(bad.len(), fields.len());
        for (p, field) in bad.iter().zip(fields) {
            match Framer::new(p.clone()) {
                Err(DspError::Check(terrain_math::CheckError::InvalidParam {
                    field: f, ..
                })) => assert_eq!(f, field),
                other => panic!("{p:?} gave {other:?}"),
            }
        }
    }

    #[test]
    fn limits_are_enforced_before_allocating() {
        // The fuzz campaign's windows (issue #15): 2^62 overflowed the ring's
        // capacity, 1e8 … 1.1e12 aborted allocating it.
        for window in [1usize << 62, 100_000_000, 1_100_000_000_000, usize::MAX] {
            match Framer::new(FramerParams {
                window,
                ..FramerParams::default()
            }) {
                Err(DspError::Check(terrain_math::CheckError::InvalidParam {
                    field,
                    value,
                    ..
                })) => {
                    assert_eq!((field, value), ("window", window.to_string()));
                }
                other => panic!("window {window} gave {other:?}"),
            }
        }
        let field_of = |p: FramerParams| match p.validate() {
            Err(DspError::Check(terrain_math::CheckError::InvalidParam { field, .. })) => {
                Some(field)
            }
            _ => None,
        };
        let with = |window, hop, sample_rate_hz| FramerParams {
            window,
            hop,
            sample_rate_hz,
            ..FramerParams::default()
        };
        let max_w = FramerParams::MAX_WINDOW;
        let max_h = FramerParams::MAX_HOP;
        let (lo, hi) = (
            FramerParams::MIN_SAMPLE_RATE_HZ,
            FramerParams::MAX_SAMPLE_RATE_HZ,
        );
        // At the limits: accepted (and the framer is planned).
        assert!(Framer::new(with(max_w, max_h, hi)).is_ok());
        assert_eq!(field_of(with(max_w, 1, lo)), None);
        // One beyond: refused, naming the field.
        assert_eq!(field_of(with(max_w + 1, 100, 100.0)), Some("window"));
        assert_eq!(field_of(with(128, max_h + 1, 100.0)), Some("hop"));
        assert_eq!(
            field_of(with(128, 100, hi * 1.000_001)),
            Some("sample_rate_hz")
        );
        assert_eq!(
            field_of(with(128, 100, lo * 0.999_999)),
            Some("sample_rate_hz")
        );
        assert_eq!(field_of(with(128, 100, 1e-300)), Some("sample_rate_hz"));
        assert_eq!(
            field_of(with(128, 100, f64::INFINITY)),
            Some("sample_rate_hz")
        );
        // The messages state the constants.
        let text = |p: FramerParams| {
            p.validate()
                .map_or_else(|e| e.to_string(), |_| String::new())
        };
        assert!(text(with(max_w + 1, 1, 100.0)).contains(&format!("and {max_w} samples")));
        assert!(text(with(128, max_h + 1, 100.0)).contains(&format!("and {max_h} samples")));
        assert!(text(with(128, 1, 0.5)).contains(&format!("between {lo} and {hi} Hz")));
    }
}
