//! Parameter and input checks shared by every crate of the workspace.
//!
//! Each crate keeps its own error enum (STYLE.md §6); what repeats between
//! them — a parameter outside its range, a buffer of the wrong length, a
//! non-finite value, too few rows — is [`CheckError`], built here once, and
//! each crate's enum converts it (`From<CheckError>`). The helpers return the
//! numbers that make the error reproducible: the field and its value, both
//! lengths, the position of the first bad value.

use thiserror::Error;

/// A parameter or an input that fails a check.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum CheckError {
    /// A parameter is outside its valid range.
    #[error("invalid parameter `{field}` = {value}: {reason}")]
    InvalidParam {
        /// The field's name in its `XxxParams` struct (or on the command line).
        field: &'static str,
        /// The offending value, printed.
        value: String,
        /// The rule it breaks.
        reason: &'static str,
    },
    /// A buffer has the wrong length.
    #[error("{what} has {got} values, expected {expected}")]
    Length {
        /// Which buffer.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The expected length.
        expected: usize,
    },
    /// A value that must be finite is NaN or ±∞.
    #[error("{what} holds a non-finite value {value} at index {index}{}", row_column(*index, *width))]
    NonFinite {
        /// Which buffer.
        what: &'static str,
        /// Flat index of the first non-finite value.
        index: usize,
        /// Row width of the buffer (1 for a vector): row = index / width.
        width: usize,
        /// The value.
        value: f64,
    },
    /// Fewer rows than a fit needs.
    #[error("{what} needs at least {needed} rows, got {got}")]
    TooFewRows {
        /// Which fit or step.
        what: &'static str,
        /// Rows given.
        got: usize,
        /// Rows needed.
        needed: usize,
    },
}

impl CheckError {
    /// Row and column of a [`CheckError::NonFinite`] value (`None` for the
    /// other variants).
    pub fn position(&self) -> Option<(usize, usize)> {
        match self {
            CheckError::NonFinite { index, width, .. } => {
                let w = (*width).max(1);
                Some((index / w, index % w))
            }
            _ => None,
        }
    }
}

/// The position of flat index `index` in rows of `width` values, for the
/// message of [`CheckError::NonFinite`]: `" (row r, column c)"`, or nothing
/// for a vector (width ≤ 1), where the index is the position.
fn row_column(index: usize, width: usize) -> String {
    if width > 1 {
        format!(" (row {}, column {})", index / width, index % width)
    } else {
        String::new()
    }
}

/// A [`CheckError::InvalidParam`]: `field` = `value` breaks `reason`.
pub fn invalid(field: &'static str, value: impl ToString, reason: &'static str) -> CheckError {
    CheckError::InvalidParam {
        field,
        value: value.to_string(),
        reason,
    }
}

/// Checks that buffer `what` has length `expected`.
pub fn check_len(what: &'static str, got: usize, expected: usize) -> Result<(), CheckError> {
    if got == expected {
        Ok(())
    } else {
        Err(CheckError::Length {
            what,
            got,
            expected,
        })
    }
}

/// Checks that `what` holds at most `max` items (rows, nodes, weights that
/// are indexed by a `u32`); the error is a [`CheckError::Length`] with `max`
/// as the expected length.
pub fn check_at_most(what: &'static str, got: usize, max: usize) -> Result<(), CheckError> {
    if got <= max {
        Ok(())
    } else {
        Err(CheckError::Length {
            what,
            got,
            expected: max,
        })
    }
}

/// Checks that every value of `v` is finite; the error names the first one
/// that is not, with `width` its row width (1 for a vector).
pub fn check_finite(what: &'static str, v: &[f64], width: usize) -> Result<(), CheckError> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(CheckError::NonFinite {
            what,
            index,
            width,
            value: v[index],
        }),
    }
}

/// Checks a row-major `n × d` matrix `what`: d ≥ 1, a length that is a
/// multiple of d, every value finite. Returns n.
///
/// The length error names the next whole number of rows as the expected
/// length.
pub fn check_matrix(what: &'static str, x: &[f64], d: usize) -> Result<usize, CheckError> {
    if d == 0 {
        return Err(invalid("d", 0, "the feature dimension must be at least 1"));
    }
    if !x.len().is_multiple_of(d) {
        return Err(CheckError::Length {
            what,
            got: x.len(),
            expected: (x.len() / d + 1) * d,
        });
    }
    check_finite(what, x, d)?;
    Ok(x.len() / d)
}

/// Checks that `value` is finite and > 0.
pub fn check_positive(field: &'static str, value: f64) -> Result<(), CheckError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, value, "must be finite and > 0"))
    }
}

/// Checks that `value` is finite and ≥ 0.
pub fn check_non_negative(field: &'static str, value: f64) -> Result<(), CheckError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(invalid(field, value, "must be finite and ≥ 0"))
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;

    #[test]
    fn messages_carry_the_numbers() {
        assert_eq!(
            invalid("k", 0, "must be at least 1").to_string(),
            "invalid parameter `k` = 0: must be at least 1"
        );
        assert_eq!(
            check_len("window", 3, 128).unwrap_err().to_string(),
            "window has 3 values, expected 128"
        );
        let e = check_finite("x", &[1.0, 2.0, 3.0, f64::NAN], 2).unwrap_err();
        assert_eq!(
            e.to_string(),
            "x holds a non-finite value NaN at index 3 (row 1, column 1)"
        );
        assert_eq!(e.position(), Some((1, 1)));
        let e = check_finite("v", &[1.0, f64::INFINITY], 1).unwrap_err();
        assert_eq!(e.to_string(), "v holds a non-finite value inf at index 1");
        assert_eq!(e.position(), Some((1, 0)));
        let e = CheckError::TooFewRows {
            what: "PCA",
            got: 1,
            needed: 2,
        };
        assert_eq!(e.to_string(), "PCA needs at least 2 rows, got 1");
        assert_eq!(e.position(), None);
    }

    #[test]
    fn matrix_rules() {
        assert_eq!(check_matrix("x", &[1.0, 2.0, 3.0, 4.0], 2).unwrap(), 2);
        assert_eq!(check_matrix("x", &[], 3).unwrap(), 0);
        assert!(matches!(
            check_matrix("x", &[1.0], 0),
            Err(CheckError::InvalidParam { field: "d", .. })
        ));
        assert!(matches!(
            check_matrix("x", &[1.0, 2.0, 3.0], 2),
            Err(CheckError::Length {
                got: 3,
                expected: 4,
                ..
            })
        ));
        assert!(matches!(
            check_matrix("x", &[1.0, f64::INFINITY], 1),
            Err(CheckError::NonFinite {
                index: 1,
                width: 1,
                ..
            })
        ));
        assert!(check_len("x", 2, 2).is_ok());
        assert!(check_at_most("rows", 7, 7).is_ok());
        assert_eq!(
            check_at_most("rows", 8, 7),
            Err(CheckError::Length {
                what: "rows",
                got: 8,
                expected: 7
            })
        );
    }

    #[test]
    fn sign_rules() {
        assert!(check_positive("c", 1e-9).is_ok());
        for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(check_positive("c", bad).is_err(), "{bad}");
        }
        assert!(check_non_negative("tol", 0.0).is_ok());
        for bad in [-1e-300, f64::NAN, f64::NEG_INFINITY] {
            assert!(check_non_negative("tol", bad).is_err(), "{bad}");
        }
    }
}
