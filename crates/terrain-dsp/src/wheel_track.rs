//! The wheel service's readings and the buffer that aligns them to IMU windows.
//!
//! The wheel service (DESIGN.md "Wheel service") reports odometry and motor
//! effort of the drive wheels at its own rate (BorealTC: ≈ 6.5 Hz; ROS
//! robots: 5–100 Hz), not synchronised with the IMU. A [`WheelTrack`] keeps
//! the latest readings in a fixed ring, checked on the way in (finite values
//! behind their valid flags, time strictly increasing), so that at the end of
//! each IMU window the wheel features can summarise the readings whose time
//! falls inside the window ([`WheelTrack::in_window`]) and judge whether the
//! stream is stale ([`WheelTrack::age_ns`]). Pushing does not allocate: the
//! ring is sized once from the longest window it must cover.

use std::fmt;

/// Most wheels (or sides) a reading carries (DESIGN.md `WheelState.v1`).
pub const MAX_WHEELS: usize = 4;

/// `flags` bit: the velocities are valid.
pub const WHEEL_VELOCITY_VALID: u32 = 1;
/// `flags` bit: the efforts (motor currents or torques) are valid.
pub const WHEEL_EFFORT_VALID: u32 = 2;

/// One wheel-service reading, the in-process form of `terrain.WheelState.v1`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelReading {
    /// Reading time in nanoseconds, on the IMU's clock.
    pub timestamp_ns: u64,
    /// Velocity of each side or wheel, m/s; left first; `n_wheels` used.
    pub velocity: [f64; MAX_WHEELS],
    /// Motor current (A) or torque of each, same order.
    pub effort: [f64; MAX_WHEELS],
    /// Entries used: 2 for the two sides of a skid-steer robot, at most 4.
    pub n_wheels: u32,
    /// Bit 0 velocity valid ([`WHEEL_VELOCITY_VALID`]), bit 1 effort valid
    /// ([`WHEEL_EFFORT_VALID`]).
    pub flags: u32,
}

impl WheelReading {
    /// A two-sided (skid-steer) reading with both parts valid, as BorealTC's
    /// `pro_XX.csv` rows (`curL, curR, velL, velR`).
    pub fn two_sided(timestamp_ns: u64, velocity: [f64; 2], effort: [f64; 2]) -> Self {
        WheelReading {
            timestamp_ns,
            velocity: [velocity[0], velocity[1], 0.0, 0.0],
            effort: [effort[0], effort[1], 0.0, 0.0],
            n_wheels: 2,
            flags: WHEEL_VELOCITY_VALID | WHEEL_EFFORT_VALID,
        }
    }

    /// The velocities in use.
    pub fn velocities(&self) -> &[f64] {
        &self.velocity[..(self.n_wheels as usize).min(MAX_WHEELS)]
    }

    /// The efforts in use.
    pub fn efforts(&self) -> &[f64] {
        &self.effort[..(self.n_wheels as usize).min(MAX_WHEELS)]
    }

    /// Whether both velocity and effort are flagged valid.
    pub fn complete(&self) -> bool {
        self.flags & (WHEEL_VELOCITY_VALID | WHEEL_EFFORT_VALID)
            == WHEEL_VELOCITY_VALID | WHEEL_EFFORT_VALID
    }
}

/// Why a [`WheelTrack`] refused a reading (it is counted and dropped; the
/// IMU path goes on).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum WheelFault {
    /// `n_wheels` is 0 or above [`MAX_WHEELS`].
    WheelCount(u32),
    /// A velocity or effort flagged valid is NaN or infinite.
    NonFinite,
    /// Neither velocity nor effort is flagged valid.
    NothingValid,
    /// Not later than the previous accepted reading.
    TimeNotIncreasing {
        /// The previous accepted reading's time, ns.
        previous_ns: u64,
        /// This reading's time, ns.
        got_ns: u64,
    },
}

impl fmt::Display for WheelFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WheelFault::WheelCount(n) => {
                write!(f, "n_wheels is {n}, expected 1..={MAX_WHEELS}")
            }
            WheelFault::NonFinite => f.write_str("a valid velocity or effort is NaN or infinite"),
            WheelFault::NothingValid => f.write_str("neither velocity nor effort is flagged valid"),
            WheelFault::TimeNotIncreasing {
                previous_ns,
                got_ns,
            } => write!(
                f,
                "timestamp {got_ns} ns is not after the previous reading's {previous_ns} ns"
            ),
        }
    }
}

/// Counters of a [`WheelTrack`] (from its creation; never decrease).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct WheelCounters {
    /// Readings offered.
    pub readings_in: u64,
    /// Readings accepted into the ring.
    pub accepted: u64,
    /// Readings refused for their wheel count, non-finite values or flags.
    pub invalid: u64,
    /// Readings refused for a time that did not increase.
    pub time_faults: u64,
}

/// The latest wheel readings, checked, in a fixed ring. See the module docs.
#[derive(Debug, Clone)]
pub struct WheelTrack {
    ring: Vec<WheelReading>,
    /// Index of the oldest reading.
    head: usize,
    len: usize,
    counters: WheelCounters,
}

impl WheelTrack {
    /// Capacity for readings over `span_ns` (the longest window to cover,
    /// plus slack) at up to `max_rate_hz`; at least 8.
    pub fn capacity_for(span_ns: u64, max_rate_hz: f64) -> usize {
        let n = (span_ns as f64 * 1e-9 * max_rate_hz.max(0.0)).ceil();
        if n.is_finite() {
            (n as usize).saturating_add(2).clamp(8, 1 << 16)
        } else {
            1 << 16
        }
    }

    /// An empty track holding up to `capacity` readings (at least 1).
    pub fn with_capacity(capacity: usize) -> Self {
        WheelTrack {
            ring: vec![WheelReading::default(); capacity.max(1)],
            head: 0,
            len: 0,
            counters: WheelCounters::default(),
        }
    }

    /// Readings it can hold; the oldest is overwritten beyond it.
    pub fn capacity(&self) -> usize {
        self.ring.len()
    }

    /// Readings held now.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether it holds no reading.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Checks a reading and keeps it if it passes. Does not allocate.
    ///
    /// # Errors
    ///
    /// The [`WheelFault`] it was refused for (also counted).
    pub fn push(&mut self, w: &WheelReading) -> Result<(), WheelFault> {
        self.counters.readings_in += 1;
        if let Err(fault) = self.check(w) {
            match fault {
                WheelFault::TimeNotIncreasing { .. } => self.counters.time_faults += 1,
                _ => self.counters.invalid += 1,
            }
            return Err(fault);
        }
        let cap = self.ring.len();
        if self.len == cap {
            self.ring[self.head] = *w;
            self.head = (self.head + 1) % cap;
        } else {
            self.ring[(self.head + self.len) % cap] = *w;
            self.len += 1;
        }
        self.counters.accepted += 1;
        Ok(())
    }

    fn check(&self, w: &WheelReading) -> Result<(), WheelFault> {
        if w.n_wheels == 0 || w.n_wheels as usize > MAX_WHEELS {
            return Err(WheelFault::WheelCount(w.n_wheels));
        }
        let vel = w.flags & WHEEL_VELOCITY_VALID != 0;
        let eff = w.flags & WHEEL_EFFORT_VALID != 0;
        if !vel && !eff {
            return Err(WheelFault::NothingValid);
        }
        let bad = |xs: &[f64]| xs.iter().any(|x| !x.is_finite());
        if (vel && bad(w.velocities())) || (eff && bad(w.efforts())) {
            return Err(WheelFault::NonFinite);
        }
        if let Some(last) = self.latest()
            && w.timestamp_ns <= last.timestamp_ns
        {
            return Err(WheelFault::TimeNotIncreasing {
                previous_ns: last.timestamp_ns,
                got_ns: w.timestamp_ns,
            });
        }
        Ok(())
    }

    /// The `i`-th reading held, oldest first.
    fn get(&self, i: usize) -> &WheelReading {
        &self.ring[(self.head + i) % self.ring.len()]
    }

    /// The latest accepted reading.
    pub fn latest(&self) -> Option<&WheelReading> {
        (self.len > 0).then(|| self.get(self.len - 1))
    }

    /// The latest reading at or before `t_ns` (the ring may hold newer
    /// ones, pushed before the IMU sample that ends a window). Does not
    /// allocate.
    pub fn latest_at(&self, t_ns: u64) -> Option<&WheelReading> {
        (0..self.len)
            .rev()
            .map(|i| self.get(i))
            .find(|w| w.timestamp_ns <= t_ns)
    }

    /// Age of the latest reading at time `now_ns` (0 if it is newer than
    /// `now_ns`); `None` if no reading was ever accepted.
    pub fn age_ns(&self, now_ns: u64) -> Option<u64> {
        self.latest().map(|w| now_ns.saturating_sub(w.timestamp_ns))
    }

    /// The readings with `start_ns ≤ t ≤ end_ns`, oldest first. Does not
    /// allocate.
    pub fn in_window(&self, start_ns: u64, end_ns: u64) -> impl Iterator<Item = &WheelReading> {
        (0..self.len)
            .map(move |i| self.get(i))
            .filter(move |w| w.timestamp_ns >= start_ns && w.timestamp_ns <= end_ns)
    }

    /// Forgets every reading (a new source); the counters stay.
    pub fn clear(&mut self) {
        self.head = 0;
        self.len = 0;
    }

    /// What it has counted.
    pub fn counters(&self) -> WheelCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(t: u64, v: f64) -> WheelReading {
        WheelReading::two_sided(t, [v, v], [1.0, 1.0])
    }

    #[test]
    fn keeps_the_latest_and_selects_a_window() {
        let mut track = WheelTrack::with_capacity(3);
        for t in 1..=5 {
            track.push(&at(t * 100, t as f64)).unwrap();
        }
        assert_eq!(track.len(), 3);
        let times: Vec<u64> = track
            .in_window(0, u64::MAX)
            .map(|w| w.timestamp_ns)
            .collect();
        assert_eq!(times, [300, 400, 500], "the ring keeps the newest three");
        let inside: Vec<u64> = track.in_window(350, 500).map(|w| w.timestamp_ns).collect();
        assert_eq!(inside, [400, 500], "both ends are inclusive");
        assert_eq!(track.age_ns(650), Some(150));
        assert_eq!(track.age_ns(10), Some(0));
        assert_eq!(track.latest_at(450).map(|w| w.timestamp_ns), Some(400));
        assert_eq!(track.latest_at(500).map(|w| w.timestamp_ns), Some(500));
        assert!(track.latest_at(299).is_none());
    }

    #[test]
    fn refuses_and_counts_faults() {
        let mut track = WheelTrack::with_capacity(4);
        track.push(&at(100, 1.0)).unwrap();
        assert_eq!(
            track.push(&at(100, 1.0)),
            Err(WheelFault::TimeNotIncreasing {
                previous_ns: 100,
                got_ns: 100
            })
        );
        assert_eq!(track.push(&at(200, f64::NAN)), Err(WheelFault::NonFinite));
        let mut none = at(300, 1.0);
        none.flags = 0;
        assert_eq!(track.push(&none), Err(WheelFault::NothingValid));
        let mut five = at(300, 1.0);
        five.n_wheels = 5;
        assert_eq!(track.push(&five), Err(WheelFault::WheelCount(5)));
        // A NaN behind a cleared flag is not looked at.
        let mut vel_only = at(400, 1.0);
        vel_only.effort[0] = f64::NAN;
        vel_only.flags = WHEEL_VELOCITY_VALID;
        track.push(&vel_only).unwrap();
        let c = track.counters();
        assert_eq!(
            (c.readings_in, c.accepted, c.invalid, c.time_faults),
            (6, 2, 3, 1)
        );
        assert!(
            track.push(&at(400, 1.0)).is_err(),
            "time is checked after a skip"
        );
    }

    #[test]
    fn capacity_covers_the_span() {
        // 1.28 s at 100 Hz → 128 + 2.
        assert_eq!(WheelTrack::capacity_for(1_280_000_000, 100.0), 130);
        assert_eq!(WheelTrack::capacity_for(1_000, 6.5), 8);
        assert_eq!(WheelTrack::capacity_for(u64::MAX, f64::INFINITY), 1 << 16);
    }
}
