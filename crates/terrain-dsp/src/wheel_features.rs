//! Wheel features: per IMU window, a summary of the wheel-service readings
//! (motor current and wheel velocity of each side) taken during the window.
//!
//! The IMU sees the ground through the chassis; the wheel service sees it
//! through the motors: a soft or sticky terrain (snow, sand) needs more
//! current for the same speed than asphalt, and the vibration spectrum
//! itself scales with speed, so the speed lets a model tell "rough" from
//! "fast" (issue #12, docs/results/classifiers.md).
//!
//! **The readings of a window** are those whose time falls in the IMU
//! window `[window_start_ns, window_end_ns]`, both ends included
//! ([`WheelTrack::in_window`]). BorealTC's service runs at ≈ 6.5 Hz, so a
//! 1.28 s window holds 8 or 9 of them. A window that holds none (a service
//! slower than the window, or a short pause) takes the **latest reading at
//! or before the window end** instead, if it is at most
//! [`WheelFeatureParams::max_age_ms`] older than the window end (default
//! [`DEFAULT_MAX_AGE_MS`] = 1000 ms). Otherwise the window is **stale**: its
//! estimate is marked degraded and counted (the engine's `wheel_stale`), and
//! its features are still filled, never NaN: from that latest reading however
//! old it is (the last known state held), or all 0 if there was never one (a
//! robot at rest) — the same rule in the batch windowing and the engine, so
//! both give the same rows.
//!
//! **Sides.** A reading carries `n` wheel entries, left first
//! ([`WheelReading`]): the left side is the mean of the first `⌈n/2⌉`
//! entries, the right side the mean of the rest (with one entry both are
//! it). BorealTC's skid-steer robot reports one value per side.
//!
//! **The columns** ([`WHEEL_FEATURE_NAMES`]), over the readings `i` of the
//! window, with `I` the current (effort) and `v` the velocity of a side:
//!
//! | name | value |
//! |---|---|
//! | `wheel.cur_l` | mean of `|I_l|` |
//! | `wheel.cur_r` | mean of `|I_r|` |
//! | `wheel.cur_sd` | population sd over the readings of `(|I_l| + |I_r|) / 2` |
//! | `wheel.vel_l` | mean of `|v_l|` |
//! | `wheel.vel_r` | mean of `|v_r|` |
//! | `wheel.turn` | mean of `|v_l − v_r|` (turn rate × track width) |
//! | `wheel.speed` | mean of `|v_l + v_r|` (twice the forward speed) |
//! | `wheel.cur_per_speed` | mean of `(|I_l| + |I_r|) / (|v_l + v_r| / 2 + 0.05)` |
//!
//! The 0.05 m/s in the last keeps it finite when the robot stands; it is the
//! feature the scikit-learn measurement used. Current features use
//! the readings whose effort is flagged valid, velocity features those whose
//! velocity is, the ratio those with both; a group with no reading in the
//! window is 0 and makes the window stale. Computing them does not allocate.

use serde::{Deserialize, Serialize};

use crate::error::{DspError, invalid};
use crate::wheel_track::{WHEEL_EFFORT_VALID, WHEEL_VELOCITY_VALID, WheelReading, WheelTrack};

/// Number of wheel feature columns.
pub const WHEEL_FEATURE_LEN: usize = 8;

/// The wheel feature columns, in output order (see the module docs).
pub const WHEEL_FEATURE_NAMES: [&str; WHEEL_FEATURE_LEN] = [
    "wheel.cur_l",
    "wheel.cur_r",
    "wheel.cur_sd",
    "wheel.vel_l",
    "wheel.vel_r",
    "wheel.turn",
    "wheel.speed",
    "wheel.cur_per_speed",
];

/// The default [`WheelFeatureParams::max_age_ms`]: 1 s, about six periods of
/// BorealTC's 6.5 Hz service and ten of a slow 10 Hz ROS one.
pub const DEFAULT_MAX_AGE_MS: f64 = 1000.0;

/// The speed (m/s) added below the current per speed, so that it stays
/// finite when the robot stands.
pub const CURRENT_PER_SPEED_FLOOR: f64 = 0.05;

fn default_max_age_ms() -> f64 {
    DEFAULT_MAX_AGE_MS
}

/// The wheel feature family's settings, the `wheel` field of a
/// `FeatureConfig` (absent: no wheel features).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WheelFeatureParams {
    /// A window without a reading of its own uses the latest earlier one if
    /// it is at most this old at the window end, ms (default
    /// [`DEFAULT_MAX_AGE_MS`]); older, the window is stale (degraded).
    #[serde(default = "default_max_age_ms")]
    pub max_age_ms: f64,
}

impl Default for WheelFeatureParams {
    fn default() -> Self {
        WheelFeatureParams {
            max_age_ms: DEFAULT_MAX_AGE_MS,
        }
    }
}

impl WheelFeatureParams {
    /// Checks `max_age_ms`: finite, ≥ 0 and at most one hour.
    pub fn validate(&self) -> Result<(), DspError> {
        if self.max_age_ms.is_finite() && (0.0..=3.6e6).contains(&self.max_age_ms) {
            Ok(())
        } else {
            Err(invalid(
                "wheel.max_age_ms",
                self.max_age_ms,
                "the wheel readings' maximum age must be finite, ≥ 0 and at most 3600000 ms",
            ))
        }
    }

    /// The maximum age in ns.
    pub fn max_age_ns(&self) -> u64 {
        (self.max_age_ms * 1e6).round() as u64
    }
}

/// What [`wheel_features`] found for a window.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WheelWindow {
    /// Readings inside the window (this many) gave every feature.
    Inside(usize),
    /// No reading inside; the latest earlier one, within the maximum age.
    Latest,
    /// Stale: no usable reading within the maximum age (or a group with no
    /// valid value); the features follow the fill rule of the module docs.
    Stale,
}

impl WheelWindow {
    /// Whether the window's estimate is degraded for lack of wheel data.
    pub fn is_stale(self) -> bool {
        self == WheelWindow::Stale
    }
}

/// The mean of one side's entries: the first `⌈n/2⌉` (left) or the rest
/// (right); with one entry, it for both.
#[inline]
fn side_mean(xs: &[f64], left: bool) -> f64 {
    let n = xs.len();
    let half = n.div_ceil(2);
    let part = if left || n < 2 {
        &xs[..half.min(n)]
    } else {
        &xs[half..]
    };
    if part.is_empty() {
        0.0
    } else {
        part.iter().sum::<f64>() / part.len() as f64
    }
}

/// The left and right values of a reading's velocities and efforts.
#[inline]
fn sides(w: &WheelReading) -> ([f64; 2], [f64; 2]) {
    let v = w.velocities();
    let e = w.efforts();
    (
        [side_mean(v, true), side_mean(v, false)],
        [side_mean(e, true), side_mean(e, false)],
    )
}

/// Sums over a set of readings; a pass does not allocate.
#[derive(Default)]
struct Sums {
    n_eff: usize,
    n_vel: usize,
    n_both: usize,
    cur: [f64; 2],
    cur_mean: f64,
    vel: [f64; 2],
    turn: f64,
    speed: f64,
    per_speed: f64,
}

impl Sums {
    fn add(&mut self, w: &WheelReading) {
        let (v, i) = sides(w);
        let eff = w.flags & WHEEL_EFFORT_VALID != 0;
        let vel = w.flags & WHEEL_VELOCITY_VALID != 0;
        if eff {
            self.n_eff += 1;
            self.cur[0] += i[0].abs();
            self.cur[1] += i[1].abs();
            self.cur_mean += (i[0].abs() + i[1].abs()) / 2.0;
        }
        if vel {
            self.n_vel += 1;
            self.vel[0] += v[0].abs();
            self.vel[1] += v[1].abs();
            self.turn += (v[0] - v[1]).abs();
            self.speed += (v[0] + v[1]).abs();
        }
        if eff && vel {
            self.n_both += 1;
            self.per_speed +=
                (i[0].abs() + i[1].abs()) / ((v[0] + v[1]).abs() / 2.0 + CURRENT_PER_SPEED_FLOOR);
        }
    }

    /// Writes the means into `out`; returns whether every group had a value.
    fn write(&self, sd: f64, out: &mut [f64; WHEEL_FEATURE_LEN]) -> bool {
        let mean = |s: f64, n: usize| if n == 0 { 0.0 } else { s / n as f64 };
        *out = [
            mean(self.cur[0], self.n_eff),
            mean(self.cur[1], self.n_eff),
            sd,
            mean(self.vel[0], self.n_vel),
            mean(self.vel[1], self.n_vel),
            mean(self.turn, self.n_vel),
            mean(self.speed, self.n_vel),
            mean(self.per_speed, self.n_both),
        ];
        self.n_eff > 0 && self.n_vel > 0 && self.n_both > 0
    }
}

/// The current sd of `readings` around `mean` (effort-valid ones only).
fn current_sd<'a>(readings: impl Iterator<Item = &'a WheelReading>, mean: f64) -> f64 {
    let (mut ss, mut n) = (0.0, 0usize);
    for w in readings.filter(|w| w.flags & WHEEL_EFFORT_VALID != 0) {
        let (_, i) = sides(w);
        let d = (i[0].abs() + i[1].abs()) / 2.0 - mean;
        ss += d * d;
        n += 1;
    }
    if n == 0 { 0.0 } else { (ss / n as f64).sqrt() }
}

/// The wheel features of the IMU window `[start_ns, end_ns]` from the
/// readings in `track`, into `out` (see the module docs for the rule when
/// the window holds none). Does not allocate.
pub fn wheel_features(
    track: &WheelTrack,
    start_ns: u64,
    end_ns: u64,
    params: &WheelFeatureParams,
    out: &mut [f64; WHEEL_FEATURE_LEN],
) -> WheelWindow {
    let mut sums = Sums::default();
    let mut n = 0;
    for w in track.in_window(start_ns, end_ns) {
        sums.add(w);
        n += 1;
    }
    if n > 0 {
        let mean = if sums.n_eff == 0 {
            0.0
        } else {
            sums.cur_mean / sums.n_eff as f64
        };
        let sd = current_sd(track.in_window(start_ns, end_ns), mean);
        return if sums.write(sd, out) {
            WheelWindow::Inside(n)
        } else {
            WheelWindow::Stale
        };
    }
    match track.latest_at(end_ns) {
        None => {
            *out = [0.0; WHEEL_FEATURE_LEN];
            WheelWindow::Stale
        }
        Some(w) => {
            let mut one = Sums::default();
            one.add(w);
            let complete = one.write(0.0, out);
            let fresh = end_ns.saturating_sub(w.timestamp_ns) <= params.max_age_ns();
            if fresh && complete {
                WheelWindow::Latest
            } else {
                WheelWindow::Stale
            }
        }
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::wheel_track::WHEEL_VELOCITY_VALID;

    /// The plain computation from a list of readings (already those of the
    /// window), two-sided complete readings only: the formulas of the table.
    pub(crate) fn oracle(readings: &[WheelReading]) -> [f64; WHEEL_FEATURE_LEN] {
        let n = readings.len() as f64;
        let mean = |f: &dyn Fn(&WheelReading) -> f64| readings.iter().map(f).sum::<f64>() / n;
        let m = |w: &WheelReading| (w.effort[0].abs() + w.effort[1].abs()) / 2.0;
        let cm = mean(&m);
        let sd = (readings.iter().map(|w| (m(w) - cm).powi(2)).sum::<f64>() / n).sqrt();
        [
            mean(&|w| w.effort[0].abs()),
            mean(&|w| w.effort[1].abs()),
            sd,
            mean(&|w| w.velocity[0].abs()),
            mean(&|w| w.velocity[1].abs()),
            mean(&|w| (w.velocity[0] - w.velocity[1]).abs()),
            mean(&|w| (w.velocity[0] + w.velocity[1]).abs()),
            mean(&|w| {
                (w.effort[0].abs() + w.effort[1].abs())
                    / ((w.velocity[0] + w.velocity[1]).abs() / 2.0 + 0.05)
            }),
        ]
    }

    pub(crate) fn reading(i: u64) -> WheelReading {
        let x = i as f64;
        WheelReading::two_sided(
            i * 153_846_154,
            [0.3 + 0.1 * (x * 0.7).sin(), 0.25 - 0.2 * (x * 0.3).cos()],
            [5.0 * (x * 1.3).sin(), -3.0 + (x * 0.9).cos()],
        )
    }

    fn close(a: &[f64], b: &[f64]) {
        for (j, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= 1e-12 * y.abs().max(1.0),
                "column {j}: {x} vs {y}"
            );
        }
    }

    #[test]
    fn equals_the_oracle_over_windows() {
        let all: Vec<WheelReading> = (0..60).map(reading).collect();
        let mut track = WheelTrack::with_capacity(64);
        for w in &all {
            track.push(w).unwrap();
        }
        let params = WheelFeatureParams::default();
        let mut out = [0.0; WHEEL_FEATURE_LEN];
        for k in 0..30u64 {
            let (start, end) = (k * 250_000_000, k * 250_000_000 + 1_270_000_000);
            let inside: Vec<WheelReading> = all
                .iter()
                .filter(|w| (start..=end).contains(&w.timestamp_ns))
                .copied()
                .collect();
            let got = wheel_features(&track, start, end, &params, &mut out);
            assert_eq!(got, WheelWindow::Inside(inside.len()));
            close(&out, &oracle(&inside));
        }
    }

    #[test]
    fn an_empty_window_takes_the_latest_reading_until_it_is_too_old() {
        let mut track = WheelTrack::with_capacity(8);
        let params = WheelFeatureParams { max_age_ms: 500.0 };
        let mut out = [1.0; WHEEL_FEATURE_LEN];
        // Never a reading: zeros, stale.
        assert_eq!(
            wheel_features(&track, 0, 100, &params, &mut out),
            WheelWindow::Stale
        );
        assert_eq!(out, [0.0; WHEEL_FEATURE_LEN]);
        let w = reading(3);
        track.push(&w).unwrap();
        let t = w.timestamp_ns;
        let one = oracle(&[w]);
        // 0.5 s after it (inclusive): the latest, fresh.
        let got = wheel_features(&track, t + 1, t + 500_000_000, &params, &mut out);
        assert_eq!(got, WheelWindow::Latest);
        close(&out, &one);
        // Later: held, but stale.
        let got = wheel_features(&track, t + 1, t + 500_000_001, &params, &mut out);
        assert_eq!(got, WheelWindow::Stale);
        close(&out, &one);
        // A window before the reading: none at or before its end.
        let got = wheel_features(&track, 0, t - 1, &params, &mut out);
        assert_eq!((got, out), (WheelWindow::Stale, [0.0; WHEEL_FEATURE_LEN]));
    }

    #[test]
    fn partial_readings_and_sides() {
        let mut track = WheelTrack::with_capacity(8);
        let mut vel_only = reading(1);
        vel_only.flags = WHEEL_VELOCITY_VALID;
        vel_only.effort = [f64::NAN; 4];
        track.push(&vel_only).unwrap();
        let mut out = [0.0; WHEEL_FEATURE_LEN];
        let got = wheel_features(&track, 0, u64::MAX, &Default::default(), &mut out);
        assert_eq!(got, WheelWindow::Stale, "no current in the window");
        assert!(out.iter().all(|v| v.is_finite()), "{out:?}");
        assert_eq!(out[3], vel_only.velocity[0].abs());
        // Four wheels: left = mean of the first two.
        let four = WheelReading {
            timestamp_ns: 1_000_000_000,
            velocity: [1.0, 3.0, -1.0, -2.0],
            effort: [2.0, 2.0, 4.0, 6.0],
            n_wheels: 4,
            flags: WHEEL_VELOCITY_VALID | WHEEL_EFFORT_VALID,
        };
        track.clear();
        track.push(&four).unwrap();
        let got = wheel_features(&track, 0, u64::MAX, &Default::default(), &mut out);
        assert_eq!(got, WheelWindow::Inside(1));
        let two = WheelReading::two_sided(1, [2.0, -1.5], [2.0, 5.0]);
        close(&out, &oracle(&[two]));
    }

    #[test]
    fn params_are_validated() {
        assert!(WheelFeatureParams::default().validate().is_ok());
        for bad in [-1.0, f64::NAN, 4e6] {
            let e = WheelFeatureParams { max_age_ms: bad }.validate();
            assert!(e.is_err(), "{bad}");
        }
        assert_eq!(WheelFeatureParams::default().max_age_ns(), 1_000_000_000);
    }
}
