//! Low energy, LE m (ALGORITHMS.md §1.6): the first `m` DAS components
//! `a_0 … a_{m−1}` (m = 6 in Ch. 8, m ∈ {8, 16, …, 56} in Ch. 7).

use crate::error::{DspError, check_len, invalid};

/// The first `m` DAS bins of a DAS of a given length.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LowEnergy {
    m: usize,
    das_len: usize,
}

impl LowEnergy {
    /// Plans LE `m` on a DAS of `das_len` bins; `1 ≤ m ≤ das_len`.
    pub fn new(m: usize, das_len: usize) -> Result<Self, DspError> {
        if m == 0 || m > das_len {
            return Err(invalid(
                "le.m",
                m,
                "must be between 1 and the number of DAS bins (window/2)",
            ));
        }
        Ok(LowEnergy { m, das_len })
    }

    /// Number of outputs, m.
    pub fn len(&self) -> usize {
        self.m
    }

    /// Always false: m ≥ 1 by construction.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Copies the first m bins of `das` into `out`.
    pub fn compute(&self, das: &[f64], out: &mut [f64]) -> Result<(), DspError> {
        check_len("DAS", das.len(), self.das_len)?;
        check_len("low-energy output", out.len(), self.m)?;
        out.copy_from_slice(&das[..self.m]);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn takes_the_first_bins() {
        let le = LowEnergy::new(3, 8).unwrap();
        let mut out = [0.0; 3];
        le.compute(&[5.0, 4.0, 3.0, 2.0, 1.0, 0.0, 0.0, 0.0], &mut out)
            .unwrap();
        assert_eq!(out, [5.0, 4.0, 3.0]);
    }

    #[test]
    fn m_is_validated() {
        assert!(LowEnergy::new(0, 64).is_err());
        assert!(LowEnergy::new(65, 64).is_err());
        assert!(LowEnergy::new(64, 64).is_ok());
    }
}
