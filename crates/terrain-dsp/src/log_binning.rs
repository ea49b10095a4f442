//! MFCC-like log binning, LB (ALGORITHMS.md §1.4, E3, A9).
//!
//! Only the lower half of the DAS is used (`a_0 … a_{M/4−1}`, i.e. `a_0..a_31` for
//! M = 128). Bin 0 is `{a_0}`; bin `i ≥ 1` covers `a_{2^{i−1}} … a_{2^i−1}` and
//! holds `2^{i−1}` entries (the printed range `2^{i−1}..2^{i−1}−1` is empty, E3).
//! Each feature is the **mean** of its members' raw amplitudes: no log of the
//! amplitudes and no DCT (A9). For M = 128 at 100 Hz the six bins span
//! 0, 0.78, 1.6–2.3, 3.1–5.5, 6.3–11.7 and 12.5–24.2 Hz.

use crate::error::{DspError, check_len, invalid};

/// A planned log binning of a DAS of a given length.
#[derive(Debug, Clone, PartialEq)]
pub struct LogBinning {
    das_len: usize,
    /// `bins + 1` edges into the DAS: bin `i` is `edges[i]..edges[i+1]`.
    edges: Vec<usize>,
}

impl LogBinning {
    /// Plans the binning of a DAS with `das_len` bins (`M/2`); `das_len/2` must be a
    /// power of two, at least 1. For the default 64 bins this gives 6 bins.
    pub fn new(das_len: usize) -> Result<Self, DspError> {
        let used = das_len / 2;
        if !das_len.is_multiple_of(2) || used == 0 || !used.is_power_of_two() {
            return Err(invalid(
                "das_len",
                das_len,
                "log binning needs a DAS of 2·2^j bins (window 4·2^j samples)",
            ));
        }
        let mut edges = vec![0, 1];
        while *edges.last().unwrap_or(&used) < used {
            let last = edges[edges.len() - 1];
            edges.push(last * 2);
        }
        Ok(LogBinning { das_len, edges })
    }

    /// Number of output bins (6 for a 64-bin DAS).
    pub fn bins(&self) -> usize {
        self.edges.len() - 1
    }

    /// The DAS index range of bin `i`.
    ///
    /// # Panics
    /// If `i >= self.bins()` (a caller bug).
    pub fn bin_range(&self, i: usize) -> std::ops::Range<usize> {
        self.edges[i]..self.edges[i + 1]
    }

    /// Writes the bin means of `das` into `out`.
    pub fn compute(&self, das: &[f64], out: &mut [f64]) -> Result<(), DspError> {
        check_len("DAS", das.len(), self.das_len)?;
        check_len("log-binning output", out.len(), self.bins())?;
        for (o, e) in out.iter_mut().zip(self.edges.windows(2)) {
            let members = &das[e[0]..e[1]];
            *o = members.iter().sum::<f64>() / members.len() as f64;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_bins_are_those_of_the_table() {
        let lb = LogBinning::new(64).unwrap();
        assert_eq!(lb.bins(), 6);
        let ranges: Vec<_> = (0..6).map(|i| lb.bin_range(i)).collect();
        assert_eq!(ranges, vec![0..1, 1..2, 2..4, 4..8, 8..16, 16..32]);
    }

    #[test]
    fn means_of_members() {
        let lb = LogBinning::new(64).unwrap();
        let das: Vec<f64> = (0..64).map(|i| i as f64).collect();
        let mut out = [0.0; 6];
        lb.compute(&das, &mut out).unwrap();
        assert_eq!(out, [0.0, 1.0, 2.5, 5.5, 11.5, 23.5]);
    }

    #[test]
    fn invalid_lengths() {
        assert!(LogBinning::new(0).is_err());
        assert!(LogBinning::new(48).is_err());
        assert!(LogBinning::new(63).is_err());
        assert_eq!(LogBinning::new(2).unwrap().bins(), 1);
        let lb = LogBinning::new(64).unwrap();
        assert!(lb.compute(&[0.0; 32], &mut [0.0; 6]).is_err());
        assert!(lb.compute(&[0.0; 64], &mut [0.0; 5]).is_err());
    }
}
