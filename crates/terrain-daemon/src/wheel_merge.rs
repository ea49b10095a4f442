//! [`WheelMerge`]: when a wheel reading reaches the engine relative to the IMU
//! samples, the same rule live and in replay.
//!
//! The wheel service is not synchronised with the IMU (DESIGN.md "Wheel
//! service"). A reading goes to the engine just before the first IMU sample
//! that is not earlier than it, so that a window ending at IMU time `t` sees
//! exactly the readings taken at or before `t` that have arrived — the
//! inclusive window end of the wheel features, and the order in which the
//! batch windowing (`terrain_eval::dataset::extract_windows`) pushes a
//! recording's readings, so that training and replay cut the same rows. A reading that
//! arrives late (after a later IMU sample was processed) goes in before the
//! next IMU sample. A reading more than [`MAX_LEAD_NS`] ahead of the IMU is
//! not on its clock (or is a glitch): it goes in at the next IMU sample too,
//! so it cannot hold back the readings behind it; the engine's wheel checks
//! judge it. Readings wait in a fixed ring of [`HOLD_CAPACITY`]; when it is
//! full the oldest goes in at once.
//!
//! Because the daemon applies this rule to the arrival order, and a recording
//! keeps the arrival order in its log times, a replay of a live recording
//! feeds the engine exactly what it got live; for a rosbag2 bag (log time =
//! the recorder's receive time) it is the timestamp merge. Nothing here
//! allocates after construction.

use terrain_dsp::WheelReading;

/// Readings held at most (2.5 s at 100 Hz).
pub const HOLD_CAPACITY: usize = 256;

/// A reading further ahead of the latest IMU sample than this is released
/// at the next IMU sample instead of waiting for its time, ns (1 s).
pub const MAX_LEAD_NS: u64 = 1_000_000_000;

/// See the module docs.
#[derive(Debug, Clone)]
pub struct WheelMerge {
    ring: Box<[WheelReading]>,
    head: usize,
    len: usize,
}

impl Default for WheelMerge {
    fn default() -> Self {
        Self::new()
    }
}

impl WheelMerge {
    /// An empty merge (allocates its ring once).
    pub fn new() -> Self {
        WheelMerge {
            ring: vec![WheelReading::default(); HOLD_CAPACITY].into_boxed_slice(),
            head: 0,
            len: 0,
        }
    }

    /// Readings waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether none waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn pop(&mut self) -> Option<WheelReading> {
        if self.len == 0 {
            return None;
        }
        let w = self.ring[self.head];
        self.head = (self.head + 1) % HOLD_CAPACITY;
        self.len -= 1;
        Some(w)
    }

    /// Takes a reading as it arrives; `release` gets the oldest one if the
    /// ring is full.
    #[inline]
    pub fn offer(&mut self, w: &WheelReading, mut release: impl FnMut(&WheelReading)) {
        if self.len == HOLD_CAPACITY
            && let Some(old) = self.pop()
        {
            release(&old);
        }
        self.ring[(self.head + self.len) % HOLD_CAPACITY] = *w;
        self.len += 1;
    }

    /// Releases, in arrival order, the readings due before an IMU sample at
    /// `imu_ns`: not later than it, or more than [`MAX_LEAD_NS`] ahead.
    #[inline]
    pub fn before_imu(&mut self, imu_ns: u64, mut release: impl FnMut(&WheelReading)) {
        let lead_limit = imu_ns.saturating_add(MAX_LEAD_NS);
        while self.len > 0 {
            let t = self.ring[self.head].timestamp_ns;
            if t > imu_ns && t <= lead_limit {
                break;
            }
            if let Some(w) = self.pop() {
                release(&w);
            }
        }
    }

    /// Releases every waiting reading (the end of a replay).
    pub fn flush(&mut self, mut release: impl FnMut(&WheelReading)) {
        while let Some(w) = self.pop() {
            release(&w);
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use proptest::prelude::*;

    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    enum Ev {
        Imu(u64),
        Wheel(u64),
    }

    fn wheel(t: u64) -> WheelReading {
        WheelReading::two_sided(t, [1.0, 1.0], [2.0, 2.0])
    }

    /// Runs the merge over an arrival sequence; returns what the engine sees.
    fn run(arrivals: &[Ev]) -> Vec<Ev> {
        let mut m = WheelMerge::new();
        let mut out = Vec::new();
        for e in arrivals {
            match *e {
                Ev::Wheel(t) => m.offer(&wheel(t), |w| out.push(Ev::Wheel(w.timestamp_ns))),
                Ev::Imu(t) => {
                    m.before_imu(t, |w| out.push(Ev::Wheel(w.timestamp_ns)));
                    out.push(Ev::Imu(t));
                }
            }
        }
        m.flush(|w| out.push(Ev::Wheel(w.timestamp_ns)));
        out
    }

    /// The oracle: every reading before the first IMU sample not earlier
    /// than it (a stable merge by time, wheel before an IMU sample of equal
    /// time).
    fn merged_by_time(imu: &[u64], wheels: &[u64]) -> Vec<Ev> {
        let mut out = Vec::new();
        let mut k = 0;
        for &t in imu {
            while k < wheels.len() && wheels[k] <= t {
                out.push(Ev::Wheel(wheels[k]));
                k += 1;
            }
            out.push(Ev::Imu(t));
        }
        out.extend(wheels[k..].iter().map(|&t| Ev::Wheel(t)));
        out
    }

    proptest! {
        /// Readings that arrive early (up to 0.5 s before their time, as a
        /// fast wheel process does) come out merged by time, exactly as the
        /// oracle says, whatever the interleaving of arrivals.
        #[test]
        fn early_readings_come_out_merged_by_time(
            n_imu in 1usize..300,
            gaps in proptest::collection::vec(1u64..40_000_000, 0..60),
            early in proptest::collection::vec(0u64..500_000_000, 60),
        ) {
            let imu: Vec<u64> = (0..n_imu as u64).map(|i| 1_000_000_000 + i * 10_000_000).collect();
            let mut wheels = Vec::new();
            let mut t = 1_000_000_000;
            for g in &gaps {
                t += g;
                wheels.push(t);
            }
            // Arrival: each reading arrives at (its time - early), before the
            // IMU samples of that time; IMU samples arrive at their time.
            let mut arrivals: Vec<(u64, u8, Ev)> = imu.iter().map(|&t| (t, 1, Ev::Imu(t))).collect();
            // The wheel stream keeps its own order: each reading arrives no
            // earlier than the one before it.
            let mut at = 0;
            for (i, &w) in wheels.iter().enumerate() {
                at = w.saturating_sub(early[i]).max(at);
                arrivals.push((at, 0, Ev::Wheel(w)));
            }
            // Stable: equal arrival times keep each stream's order.
            arrivals.sort_by_key(|a| (a.0, a.1));
            let got = run(&arrivals.iter().map(|a| a.2).collect::<Vec<_>>());
            prop_assert_eq!(got, merged_by_time(&imu, &wheels));
        }
    }

    #[test]
    fn late_far_and_overflowing_readings() {
        // Late: a reading of t = 15 after IMU 20 goes in before IMU 30.
        let got = run(&[Ev::Imu(10), Ev::Imu(20), Ev::Wheel(15), Ev::Imu(30)]);
        assert_eq!(got, [Ev::Imu(10), Ev::Imu(20), Ev::Wheel(15), Ev::Imu(30)]);
        // Far ahead (another clock): released at the next IMU sample, and
        // the readings behind it are not held back.
        let far = 20 + MAX_LEAD_NS + 1;
        let got = run(&[Ev::Imu(10), Ev::Wheel(far), Ev::Wheel(12), Ev::Imu(20)]);
        assert_eq!(
            got,
            [Ev::Imu(10), Ev::Wheel(far), Ev::Wheel(12), Ev::Imu(20)]
        );
        // Within the lead: held until its time.
        let near = 10 + MAX_LEAD_NS;
        let got = run(&[Ev::Imu(10), Ev::Wheel(near), Ev::Imu(20)]);
        assert_eq!(got, [Ev::Imu(10), Ev::Imu(20), Ev::Wheel(near)]);
        // Full: the oldest goes in at once, in order.
        let mut m = WheelMerge::new();
        let mut out = Vec::new();
        for t in 0..HOLD_CAPACITY as u64 + 3 {
            m.offer(&wheel(1000 + t), |w| out.push(w.timestamp_ns));
        }
        assert_eq!(out, [1000, 1001, 1002]);
        assert_eq!(m.len(), HOLD_CAPACITY);
    }
}
