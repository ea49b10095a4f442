//! What the four test types share: every binary test is a sparse linear one,
//! `bit = 1 iff Σ_t w_t·x[f_t] + b < 0` (the bit convention of (5.1) does not
//! matter, ALGORITHMS.md §2.7; the strict `<` makes the compare test exactly
//! `x_u < x_v`), stored flat; the balanced subsample a test is fitted on; and
//! the information gain the random linear test (and one Fisher threshold)
//! maximises.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use terrain_math::CheckError;

use crate::error::{ClassifierError, check_at_most, check_finite};

/// One fitted test: its features, weights and bias.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct LinearTest {
    pub(super) features: Vec<u32>,
    pub(super) weights: Vec<f64>,
    pub(super) bias: f64,
}

impl LinearTest {
    /// The test's bit for a row restricted to its features (`z` has the
    /// test's features in order).
    pub(super) fn bit_restricted(&self, z: &[f64]) -> bool {
        let mut s = self.bias;
        for (w, v) in self.weights.iter().zip(z) {
            s += w * v;
        }
        s < 0.0
    }
}

/// All tests of a model, flat: test `t` uses `features[offsets[t]..offsets[t+1]]`
/// with the same range of `weights`, and `bias[t]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct TestBank {
    offsets: Vec<u32>,
    features: Vec<u32>,
    weights: Vec<f64>,
    bias: Vec<f64>,
}

impl TestBank {
    /// Packs fitted tests (at most `u32::MAX` weights in all).
    pub(super) fn from_tests(tests: &[LinearTest]) -> Result<Self, ClassifierError> {
        let total: usize = tests.iter().map(|t| t.features.len()).sum();
        check_at_most("random ferns test weights", total, u32::MAX as usize)?;
        let mut bank = TestBank {
            offsets: Vec::with_capacity(tests.len() + 1),
            features: Vec::with_capacity(total),
            weights: Vec::with_capacity(total),
            bias: Vec::with_capacity(tests.len()),
        };
        bank.offsets.push(0);
        for t in tests {
            bank.features.extend_from_slice(&t.features);
            bank.weights.extend_from_slice(&t.weights);
            bank.bias.push(t.bias);
            bank.offsets.push(bank.features.len() as u32);
        }
        Ok(bank)
    }

    /// Number of tests.
    pub(super) fn len(&self) -> usize {
        self.bias.len()
    }

    /// Bit of test `t` for row `x` (full dimension). `t < len()` and a valid
    /// bank with features below `x.len()` are the caller's to ensure.
    #[inline]
    pub(super) fn bit(&self, t: usize, x: &[f64]) -> bool {
        let (a, b) = (self.offsets[t] as usize, self.offsets[t + 1] as usize);
        let mut s = self.bias[t];
        for (w, &f) in self.weights[a..b].iter().zip(&self.features[a..b]) {
            s += w * x[f as usize];
        }
        s < 0.0
    }

    /// The state `Σ_b bit_b·2^b` of the fern made of tests `tests` for row `x`.
    #[inline]
    pub(super) fn state(&self, tests: std::ops::Range<usize>, x: &[f64]) -> usize {
        let mut s = 0;
        for (b, t) in tests.enumerate() {
            s |= usize::from(self.bit(t, x)) << b;
        }
        s
    }

    /// Checks a deserialised bank: `n_tests` tests, offsets starting at 0,
    /// non-decreasing and ending at the weight count, features below `dim`,
    /// finite weights and biases.
    pub(super) fn validate(&self, n_tests: usize, dim: usize) -> Result<(), ClassifierError> {
        let bad = |detail: String| ClassifierError::Numerical {
            what: "random ferns test check",
            detail,
        };
        if self.bias.len() != n_tests {
            return Err(CheckError::Length {
                what: "random ferns tests",
                got: self.bias.len(),
                expected: n_tests,
            }
            .into());
        }
        if self.offsets.len() != n_tests + 1 {
            return Err(CheckError::Length {
                what: "random ferns test offsets",
                got: self.offsets.len(),
                expected: n_tests + 1,
            }
            .into());
        }
        if self.weights.len() != self.features.len() {
            return Err(CheckError::Length {
                what: "random ferns test weights",
                got: self.weights.len(),
                expected: self.features.len(),
            }
            .into());
        }
        if self.offsets.first() != Some(&0)
            || self.offsets.last().map(|&o| o as usize) != Some(self.features.len())
            || self.offsets.windows(2).any(|w| w[0] > w[1])
        {
            return Err(bad(format!(
                "test offsets must rise from 0 to {}",
                self.features.len()
            )));
        }
        if let Some((i, &f)) = self
            .features
            .iter()
            .enumerate()
            .find(|&(_, &f)| f as usize >= dim)
        {
            return Err(bad(format!(
                "test weight {i} uses feature {f}, the dimension is {dim}"
            )));
        }
        check_finite("random ferns test weights", &self.weights, 1)?;
        check_finite("random ferns test biases", &self.bias, 1)?;
        Ok(())
    }
}

/// A uniform index below `n` (`1 ≤ n ≤ u32::MAX`), drawn as a `u32` so that
/// the stream is the same on 32- and 64-bit targets.
#[inline]
pub(super) fn below(rng: &mut ChaCha8Rng, n: usize) -> usize {
    rng.random_range(0..n as u32) as usize
}

/// A generator for item `i` of a batch fitted in parallel: item `i` draws only
/// from its own stream, seeded by the `i`-th `u64` of the master generator.
pub(super) fn item_seeds(seed: u64, n: usize) -> Vec<u64> {
    let mut master = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| master.random()).collect()
}

/// `n_f` distinct features out of `d` (partial Fisher–Yates), ascending.
pub(super) fn draw_features(rng: &mut ChaCha8Rng, d: usize, n_f: usize) -> Vec<u32> {
    let mut all: Vec<u32> = (0..d as u32).collect();
    for i in 0..n_f.min(d) {
        let j = i + below(rng, d - i);
        all.swap(i, j);
    }
    all.truncate(n_f.min(d));
    all.sort_unstable();
    all
}

/// `n` rows of `pool` (non-empty): without replacement if the pool has at
/// least `n`, else with replacement (§2.7).
pub(super) fn draw_rows(rng: &mut ChaCha8Rng, pool: &[u32], n: usize) -> Vec<u32> {
    if pool.len() >= n {
        let mut p = pool.to_vec();
        for i in 0..n {
            let j = i + below(rng, p.len() - i);
            p.swap(i, j);
        }
        p.truncate(n);
        p
    } else {
        (0..n).map(|_| pool[below(rng, pool.len())]).collect()
    }
}

/// A test's balanced subsample restricted to features: `pos` and `neg` are
/// row-major `n_P × n_f` matrices.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Subsample {
    pub(super) n_f: usize,
    pub(super) pos: Vec<f64>,
    pub(super) neg: Vec<f64>,
}

impl Subsample {
    /// Gathers `rows` of the row-major `x` (dimension `d`) at `features`.
    pub(super) fn gather(x: &[f64], d: usize, pos: &[u32], neg: &[u32], features: &[u32]) -> Self {
        let take = |rows: &[u32]| {
            rows.iter()
                .flat_map(|&r| {
                    features
                        .iter()
                        .map(move |&f| x[r as usize * d + f as usize])
                })
                .collect()
        };
        Subsample {
            n_f: features.len(),
            pos: take(pos),
            neg: take(neg),
        }
    }

    /// Number of positive rows (equal to the negatives).
    pub(super) fn n_pos(&self) -> usize {
        self.pos.len() / self.n_f.max(1)
    }

    /// Number of negative rows.
    pub(super) fn n_neg(&self) -> usize {
        self.neg.len() / self.n_f.max(1)
    }
}

/// Entropy (nats) of a two-class count, 0·log 0 = 0.
fn entropy2(a: usize, b: usize) -> f64 {
    let n = (a + b) as f64;
    let h = |c: usize| {
        if c == 0 {
            0.0
        } else {
            let p = c as f64 / n;
            -p * p.ln()
        }
    };
    if a + b == 0 { 0.0 } else { h(a) + h(b) }
}

/// Information gain `H(Q) − Σ_{b∈{0,1}} |Q_b|/|Q|·H(Q_b)` (E14) of a test that
/// sets the bit on `pos_ones` of `n_pos` positives and `neg_ones` of `n_neg`
/// negatives, the entropy over the test's two labels (its target class and the
/// rest).
pub(super) fn information_gain(
    pos_ones: usize,
    n_pos: usize,
    neg_ones: usize,
    n_neg: usize,
) -> f64 {
    let n = (n_pos + n_neg) as f64;
    let ones = pos_ones + neg_ones;
    let zeros = n_pos + n_neg - ones;
    entropy2(n_pos, n_neg)
        - ones as f64 / n * entropy2(pos_ones, neg_ones)
        - zeros as f64 / n * entropy2(n_pos - pos_ones, n_neg - neg_ones)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn information_gain_is_hand_checked() {
        // A perfect split of 4 + 4 gains H(Q) = ln 2.
        assert!((information_gain(4, 4, 0, 4) - 2f64.ln()).abs() < 1e-15);
        assert!((information_gain(0, 4, 4, 4) - 2f64.ln()).abs() < 1e-15);
        // A split that keeps the proportions gains nothing.
        assert!(information_gain(2, 4, 2, 4).abs() < 1e-15);
        assert_eq!(information_gain(0, 4, 0, 4), 0.0);
        // 3 of 4 positives and 1 of 4 negatives on side 1: both children have
        // entropy H(3/4) = −(3/4)ln(3/4) − (1/4)ln(1/4).
        let h = -(0.75f64 * 0.75f64.ln() + 0.25 * 0.25f64.ln());
        assert!((information_gain(3, 4, 1, 4) - (2f64.ln() - h)).abs() < 1e-15);
    }

    #[test]
    fn bank_bits_match_the_tests_and_states_pack_bits_low_first() {
        let tests = [
            LinearTest {
                features: vec![0, 2],
                weights: vec![1.0, -1.0],
                bias: 0.0,
            },
            LinearTest {
                features: vec![1],
                weights: vec![2.0],
                bias: -1.0,
            },
        ];
        let bank = TestBank::from_tests(&tests).unwrap();
        bank.validate(2, 3).unwrap();
        let x = [0.0, 1.0, 0.5];
        assert!(bank.bit(0, &x)); // 0 − 0.5 < 0
        assert!(!bank.bit(1, &x)); // 2 − 1 ≥ 0
        assert_eq!(bank.state(0..2, &x), 1);
        assert_eq!(bank.state(0..2, &[0.0, 0.0, 0.5]), 3);
        assert!(tests[0].bit_restricted(&[0.0, 0.5]));
        assert!(bank.validate(2, 2).is_err());
        assert!(bank.validate(3, 3).is_err());
    }

    #[test]
    fn row_draws_replace_only_when_the_pool_is_short() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let pool: Vec<u32> = (10..20).collect();
        let mut d = draw_rows(&mut rng, &pool, 10);
        d.sort_unstable();
        assert_eq!(d, pool);
        let d = draw_rows(&mut rng, &pool[..2], 50);
        assert_eq!(d.len(), 50);
        assert!(d.iter().all(|r| *r == 10 || *r == 11));
        let f = draw_features(&mut rng, 7, 3);
        assert_eq!(f.len(), 3);
        assert!(f.windows(2).all(|w| w[0] < w[1]) && f[2] < 7);
        assert_eq!(draw_features(&mut rng, 3, 3), [0, 1, 2]);
    }
}
