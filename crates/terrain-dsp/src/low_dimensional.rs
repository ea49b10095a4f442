//! Low-dimensional descriptor, LD (ALGORITHMS.md §1.5, A10).
//!
//! Six numbers of the raw window `s` (no FFT):
//! `[sign changes, r_1, ‖s‖₂, min s, max s, std s]` where
//! - sign changes are counted on the mean-removed signal,
//!   `#{t ∈ [1, M−1] : (s_t − s̄)(s_{t−1} − s̄) < 0}` (A10: the raw vertical
//!   acceleration carries gravity and would have almost none);
//! - `r_1 = Σ_{t=0}^{M−2}(s_t − s̄)(s_{t+1} − s̄) / Σ_t (s_t − s̄)²`, and 0 for a
//!   constant window (the ratio is 0/0 there, up to rounding residue; 0 is
//!   "no correlation");
//! - the norm is of the raw `s`; the std uses ddof = 1.

use crate::error::{DspError, check_len};
use terrain_math::CheckError;

/// Number of LD values per window.
pub const LD_LEN: usize = 6;

/// Column suffixes of the LD values, in output order.
pub const LD_NAMES: [&str; LD_LEN] = ["zc", "r1", "norm", "min", "max", "std"];

/// The low-dimensional descriptor; stateless, so it needs no planning.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LowDimensionalDescriptor;

impl LowDimensionalDescriptor {
    /// Writes the six LD values of `window` (at least 2 samples) into `out`.
    pub fn compute(&self, window: &[f64], out: &mut [f64]) -> Result<(), DspError> {
        if window.len() < 2 {
            return Err(CheckError::Length {
                what: "window",
                got: window.len(),
                expected: 2,
            }
            .into());
        }
        check_len("LD output", out.len(), LD_LEN)?;
        let n = window.len() as f64;
        let mean = window.iter().sum::<f64>() / n;
        let mut ss = 0.0;
        let mut norm2 = 0.0;
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        for &v in window {
            let d = v - mean;
            ss += d * d;
            norm2 += v * v;
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let mut crossings = 0usize;
        let mut lag1 = 0.0;
        for pair in window.windows(2) {
            let a = pair[0] - mean;
            let b = pair[1] - mean;
            let p = a * b;
            lag1 += p;
            if p < 0.0 {
                crossings += 1;
            }
        }
        out[0] = crossings as f64;
        // A constant window still leaves rounding residue in each deviation: the
        // sequentially summed mean errs by up to n·ε·max|s|. Below n such squared
        // residues, r_1 is 0/0 noise.
        let scale = lo.abs().max(hi.abs());
        let floor = n * (n * f64::EPSILON * scale).powi(2);
        out[1] = if ss > floor { lag1 / ss } else { 0.0 };
        out[2] = norm2.sqrt();
        out[3] = lo;
        out[4] = hi;
        out[5] = (ss / (n - 1.0)).sqrt();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_checked() {
        let s = [1.0, 3.0, 1.0, 3.0];
        let mut out = [0.0; 6];
        LowDimensionalDescriptor.compute(&s, &mut out).unwrap();
        // mean 2, deviations -1, 1, -1, 1: three sign changes, r1 = -3/4.
        assert_eq!(out[0], 3.0);
        assert_eq!(out[1], -0.75);
        assert_eq!(out[2], 20f64.sqrt());
        assert_eq!(out[3], 1.0);
        assert_eq!(out[4], 3.0);
        assert!((out[5] - (4.0f64 / 3.0).sqrt()).abs() < 1e-15);
    }

    #[test]
    fn constant_window() {
        let mut out = [0.0; 6];
        LowDimensionalDescriptor
            .compute(&[9.81; 128], &mut out)
            .unwrap();
        assert_eq!(out[0], 0.0);
        assert_eq!(out[1], 0.0, "{out:?}");
        assert!(out[5] < 1e-12);
    }

    #[test]
    fn lengths() {
        assert!(
            LowDimensionalDescriptor
                .compute(&[1.0], &mut [0.0; 6])
                .is_err()
        );
        assert!(
            LowDimensionalDescriptor
                .compute(&[1.0, 2.0], &mut [0.0; 5])
                .is_err()
        );
    }
}
