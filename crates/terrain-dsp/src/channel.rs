//! IMU readings and the channels a window can be cut from.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::DspError;

/// One IMU reading as the DSP stages see it.
///
/// Units: `timestamp_ns` in nanoseconds (any epoch, monotonic within a stream),
/// `accel` in m/s² (specific force, gravity included, body frame, z up),
/// `gyro` in rad/s. This mirrors the shared-memory `ImuSample` of DESIGN.md
/// without depending on the IPC crate.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuReading {
    /// Sample time in nanoseconds.
    pub timestamp_ns: u64,
    /// Acceleration `[ax, ay, az]` in m/s².
    pub accel: [f64; 3],
    /// Angular rate `[gx, gy, gz]` in rad/s.
    pub gyro: [f64; 3],
}

/// A scalar signal derived from an [`ImuReading`], framed into windows.
///
/// The text names (`ax` … `gz`, `amag`) are used in feature-column names
/// (`az.lb0`), on the command line and in model files.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Channel {
    /// Longitudinal acceleration, m/s².
    Ax,
    /// Lateral acceleration, m/s².
    Ay,
    /// Vertical acceleration, m/s² (the dissertation's channel, A3).
    Az,
    /// Roll rate, rad/s.
    Gx,
    /// Pitch rate, rad/s.
    Gy,
    /// Yaw rate, rad/s.
    Gz,
    /// Acceleration magnitude √(ax²+ay²+az²), m/s².
    Amag,
}

impl Channel {
    /// The six raw IMU axes (accelerations, then angular rates).
    pub const SIX_AXES: [Channel; 6] = [
        Channel::Ax,
        Channel::Ay,
        Channel::Az,
        Channel::Gx,
        Channel::Gy,
        Channel::Gz,
    ];

    /// Every channel, in the canonical order: the six axes, then the derived
    /// magnitude.
    pub const ALL: [Channel; 7] = {
        let mut all = [Channel::Amag; 7];
        let mut i = 0;
        while i < Channel::SIX_AXES.len() {
            all[i] = Channel::SIX_AXES[i];
            i += 1;
        }
        all
    };

    /// The channel's value in one reading.
    #[inline]
    pub fn value(self, r: &ImuReading) -> f64 {
        match self {
            Channel::Ax => r.accel[0],
            Channel::Ay => r.accel[1],
            Channel::Az => r.accel[2],
            Channel::Gx => r.gyro[0],
            Channel::Gy => r.gyro[1],
            Channel::Gz => r.gyro[2],
            Channel::Amag => {
                let [x, y, z] = r.accel;
                (x * x + y * y + z * z).sqrt()
            }
        }
    }

    /// The short name used in column names and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Ax => "ax",
            Channel::Ay => "ay",
            Channel::Az => "az",
            Channel::Gx => "gx",
            Channel::Gy => "gy",
            Channel::Gz => "gz",
            Channel::Amag => "amag",
        }
    }

    /// Parses a comma-separated list such as `az,ax,gz` (`all` gives the six axes).
    pub fn parse_list(text: &str) -> Result<Vec<Channel>, DspError> {
        if text.trim() == "all" {
            return Ok(Channel::SIX_AXES.to_vec());
        }
        text.split(',').map(|t| t.trim().parse()).collect()
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Channel {
    type Err = DspError;

    /// Accepts the short names and, for angular rates, BorealTC's `wx`/`wy`/`wz`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s {
            "ax" => Channel::Ax,
            "ay" => Channel::Ay,
            "az" => Channel::Az,
            "gx" | "wx" => Channel::Gx,
            "gy" | "wy" => Channel::Gy,
            "gz" | "wz" => Channel::Gz,
            "amag" => Channel::Amag,
            _ => {
                return Err(DspError::UnknownName {
                    what: "channel",
                    value: s.to_string(),
                    expected: "ax, ay, az, gx, gy, gz (or wx, wy, wz), amag, all",
                });
            }
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for c in Channel::ALL {
            assert_eq!(c.name().parse::<Channel>().unwrap(), c);
        }
        assert_eq!("wz".parse::<Channel>().unwrap(), Channel::Gz);
    }

    #[test]
    fn unknown_channel_is_named() {
        let e = Channel::parse_list("az,bx").unwrap_err();
        assert!(e.to_string().contains("`bx`"), "{e}");
    }

    #[test]
    fn all_is_six_axes() {
        assert_eq!(
            Channel::parse_list("all").unwrap(),
            Channel::SIX_AXES.to_vec()
        );
    }

    #[test]
    fn magnitude() {
        let r = ImuReading {
            accel: [3.0, 4.0, 12.0],
            ..Default::default()
        };
        assert_eq!(Channel::Amag.value(&r), 13.0);
    }
}
