//! Log compression of the spectral descriptors, and the DC (gravity) bin.
//!
//! Amplitude spectra of vibration span orders of magnitude between terrains,
//! runs and axes, and one drive that is rougher than another shifts every raw
//! amplitude by a factor. Logarithms turn that factor into an offset and
//! spread the small amplitudes that distinguish smooth terrains, so that the
//! z-scored columns of a model trained on some runs still sit in range on a
//! run it never saw (docs/results/classifiers.md measures it, leave-runs-out).
//!
//! [`Compression::Log`] maps each value `v ≥ 0` of a descriptor to
//! `ln(v + floor)`; the floor keeps an empty band (`v = 0`) finite and sets how
//! far below the noise the log may reach. The default floor,
//! [`DEFAULT_LOG_FLOOR`] = 1e-3, is in the descriptor's units (channel units
//! × samples, no 1/M): far below the smallest band mean of the six BorealTC
//! axes, so it only guards against zeros. It applies to every DAS, LB and LE
//! value, and to the two non-negative magnitudes of the LD (`norm` and `std`);
//! the LD's sign-change count, lag-1 correlation, minimum and maximum are no
//! amplitudes (the last three can be negative) and stay as they are.
//!
//! [`DcBin::Drop`] removes the DC bin: DAS bin 0, which is also LB bin 0 and
//! LE bin 0 (`|Σ s_t|`, on `az` ≈ g·M ≈ 1256 m/s² · samples). It measures
//! the window's mean, i.e. gravity projected on the axis, so it follows the
//! vehicle's tilt rather than the ground, and a model that leans on it does
//! not carry over to a drive on another slope. Dropping it removes exactly
//! one column per channel; the other columns keep their names (`az.das1` is
//! still bin 1). On BorealTC, runs held out, dropping it lowers every
//! classifier (docs/results/classifiers.md): there the tilt of a run goes
//! with its terrain, so the default is [`DcBin::Keep`].

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{DspError, invalid};

/// The default floor of [`Compression::Log`], in descriptor units.
pub const DEFAULT_LOG_FLOOR: f64 = 1e-3;

/// How a descriptor's values are compressed; written `none`, `log` (the
/// default floor) or `log:FLOOR` on the command line and in files.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Compression {
    /// The raw values (the default: every file written before compression
    /// existed means this).
    #[default]
    None,
    /// `v → ln(v + floor)`, `floor` finite and > 0.
    Log {
        /// Added before the logarithm (default [`DEFAULT_LOG_FLOOR`]).
        floor: f64,
    },
}

impl Compression {
    /// Log compression with the default floor.
    pub const LOG: Compression = Compression::Log {
        floor: DEFAULT_LOG_FLOOR,
    };

    /// Whether this is [`Compression::None`] (then it is not serialised, so
    /// that older model and feature files read and write the same).
    pub fn is_none(&self) -> bool {
        matches!(self, Compression::None)
    }

    /// Checks the floor: finite and > 0.
    pub fn validate(&self) -> Result<(), DspError> {
        match *self {
            Compression::None => Ok(()),
            Compression::Log { floor } if floor.is_finite() && floor > 0.0 => Ok(()),
            Compression::Log { floor } => Err(invalid(
                "compression",
                format!("log:{floor}"),
                "the log floor must be finite and > 0",
            )),
        }
    }

    /// The compressed value of `v` (`v` itself for [`Compression::None`]).
    #[inline]
    pub fn apply(&self, v: f64) -> f64 {
        match *self {
            Compression::None => v,
            Compression::Log { floor } => (v + floor).ln(),
        }
    }

    /// The column-name prefix: `log` or nothing.
    pub fn prefix(&self) -> &'static str {
        match self {
            Compression::None => "",
            Compression::Log { .. } => "log",
        }
    }
}

impl fmt::Display for Compression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Compression::None => f.write_str("none"),
            // `{}` of an f64 is its shortest form that reads back exactly.
            Compression::Log { floor } => write!(f, "log:{floor}"),
        }
    }
}

impl FromStr for Compression {
    type Err = DspError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let unknown = || DspError::UnknownName {
            what: "compression",
            value: s.to_string(),
            expected: "none, log, log:FLOOR (FLOOR finite and > 0)",
        };
        let c = match s {
            "none" => Compression::None,
            "log" => Compression::LOG,
            _ => {
                let floor = s.strip_prefix("log:").ok_or_else(unknown)?;
                Compression::Log {
                    floor: floor.parse().map_err(|_| unknown())?,
                }
            }
        };
        c.validate()?;
        Ok(c)
    }
}

impl TryFrom<String> for Compression {
    type Error = DspError;
    fn try_from(s: String) -> Result<Self, Self::Error> {
        s.parse()
    }
}

impl From<Compression> for String {
    fn from(c: Compression) -> String {
        c.to_string()
    }
}

/// What happens to the DC bin (DAS/LB/LE bin 0) of each channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DcBin {
    /// Kept (the default: every file written before the option existed
    /// means this).
    #[default]
    Keep,
    /// Removed: one column fewer per channel.
    Drop,
}

impl DcBin {
    /// Whether this is [`DcBin::Keep`] (then it is not serialised).
    pub fn is_keep(&self) -> bool {
        matches!(self, DcBin::Keep)
    }

    /// Columns skipped at the start of each channel's descriptor.
    pub fn skip(&self) -> usize {
        match self {
            DcBin::Keep => 0,
            DcBin::Drop => 1,
        }
    }
}

impl fmt::Display for DcBin {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            DcBin::Keep => "keep",
            DcBin::Drop => "drop",
        })
    }
}

impl FromStr for DcBin {
    type Err = DspError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "keep" => Ok(DcBin::Keep),
            "drop" => Ok(DcBin::Drop),
            _ => Err(DspError::UnknownName {
                what: "DC bin option",
                value: s.to_string(),
                expected: "keep, drop",
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn names_parse_print_and_validate() {
        for c in [
            Compression::None,
            Compression::LOG,
            Compression::Log { floor: 0.25 },
            Compression::Log { floor: 1e-12 },
        ] {
            assert_eq!(c.to_string().parse::<Compression>().unwrap(), c, "{c}");
        }
        assert_eq!("log".parse::<Compression>().unwrap(), Compression::LOG);
        assert_eq!(Compression::LOG.to_string(), "log:0.001");
        for bad in ["log:0", "log:-1", "log:inf", "log:NaN", "log:", "ln", "LOG"] {
            let e = bad.parse::<Compression>().unwrap_err().to_string();
            assert!(e.contains("compression"), "{bad}: {e}");
        }
        let e = Compression::Log { floor: 0.0 }
            .validate()
            .unwrap_err()
            .to_string();
        assert!(e.contains("log:0") && e.contains("> 0"), "{e}");
        for d in [DcBin::Keep, DcBin::Drop] {
            assert_eq!(d.to_string().parse::<DcBin>().unwrap(), d);
        }
        assert!("remove".parse::<DcBin>().is_err());
    }

    #[test]
    fn log_is_ln_of_value_plus_floor() {
        let c = Compression::Log { floor: 0.5 };
        assert_eq!(c.apply(0.0), 0.5f64.ln());
        assert_eq!(c.apply(2.0), 2.5f64.ln());
        assert_eq!(Compression::None.apply(3.0), 3.0);
    }

    proptest! {
        #[test]
        fn log_is_monotone(a in 0.0f64..1e6, b in 0.0f64..1e6, floor in 1e-9f64..10.0) {
            let c = Compression::Log { floor };
            let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
            prop_assert!(c.apply(lo) <= c.apply(hi));
            prop_assert!(c.apply(lo).is_finite());
        }
    }
}
