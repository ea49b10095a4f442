//! The ferns' leaf tables: the class counts `N_{l,s,j}` of the full training
//! set per fern `l` and state `s` (ALGORITHMS.md §2.7), stored sparsely (only
//! states some training row reaches: with n_B = 16 a fern has 65 536 states
//! and a training set of a few thousand rows), with a dense state → row lookup
//! built on load for the per-window path.

use serde::{Deserialize, Serialize};

use super::test_bank::TestBank;
use crate::classifier::TrainingSet;
use terrain_math::CheckError;

use crate::error::ClassifierError;

/// The observed states of one fern (ascending) and their class counts
/// (`states.len() × k`, row-major).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FernTable {
    pub(super) states: Vec<u32>,
    pub(super) counts: Vec<u32>,
}

impl FernTable {
    /// Counts the training rows of `data` per state of the fern made of the
    /// bank's tests `tests` (at most 16).
    pub(super) fn count(
        bank: &TestBank,
        data: &TrainingSet<'_>,
        tests: std::ops::Range<usize>,
    ) -> Self {
        let k = data.n_classes();
        let mut dense = vec![0u32; (1usize << tests.len()) * k];
        for (i, &label) in data.y().iter().enumerate() {
            let s = bank.state(tests.clone(), data.row(i));
            dense[s * k + label as usize] += 1;
        }
        let mut table = FernTable {
            states: Vec::new(),
            counts: Vec::new(),
        };
        for (s, c) in dense.chunks_exact(k).enumerate() {
            if c.iter().any(|&v| v > 0) {
                table.states.push(s as u32);
                table.counts.extend_from_slice(c);
            }
        }
        table
    }

    /// Class counts of the `pos`-th observed state.
    #[inline]
    pub(super) fn counts(&self, pos: usize, k: usize) -> &[u32] {
        &self.counts[pos * k..(pos + 1) * k]
    }

    /// Checks a deserialised table of fern `fern` with `n_bits` tests: states
    /// strictly ascending below `2^n_bits`, `states × k` counts.
    pub(super) fn validate(
        &self,
        fern: usize,
        n_bits: usize,
        k: usize,
    ) -> Result<(), ClassifierError> {
        if self.counts.len() != self.states.len() * k {
            return Err(CheckError::Length {
                what: "random ferns leaf counts",
                got: self.counts.len(),
                expected: self.states.len() * k,
            }
            .into());
        }
        let limit = 1u64 << n_bits;
        if self.states.windows(2).any(|w| w[0] >= w[1])
            || self.states.last().is_some_and(|&s| u64::from(s) >= limit)
        {
            return Err(ClassifierError::Numerical {
                what: "random ferns leaf table check",
                detail: format!(
                    "fern {fern}: states must be strictly ascending and below 2^{n_bits} = {limit}"
                ),
            });
        }
        Ok(())
    }
}

/// The dense lookup `(fern l, state s) → 1 + position of s in table l`, 0 for a
/// state no training row reached, at index `l · 2^n_B + s`.
pub(super) fn build_lookup(tables: &[FernTable], tests_per_fern: usize) -> Vec<u32> {
    let stride = 1usize << tests_per_fern;
    let mut lookup = vec![0u32; tables.len() * stride];
    for (l, t) in tables.iter().enumerate() {
        for (pos, &s) in t.states.iter().enumerate() {
            lookup[l * stride + s as usize] = pos as u32 + 1;
        }
    }
    lookup
}
