//! The dissertation's random reruns: every 5-class experiment is repeated 50 times
//! with fresh random paths and the TPRs averaged (§4.5.1, §6.4.1; ALGORITHMS.md
//! §1.2 "Repetitions").
//!
//! **Seeds.** Rerun `i` gets the `i`-th output (0-based) of the SplitMix64
//! generator started at state `base_seed` (Steele, Lea & Flood 2014; Vigna's
//! reference `splitmix64.c`): `seed_i = mix(base_seed + (i + 1)·γ)` with
//! γ = `0x9E3779B97F4A7C15` and `mix` the SplitMix64 finaliser, all mod 2⁶⁴.
//! Outputs of one stream are distinct (the state steps by an odd constant and
//! `mix` is a bijection), and nearby base seeds (0, 1, 2, …) give unrelated
//! streams, unlike `base_seed + i`, which would share seeds between experiments.

use rayon::prelude::*;

/// The dissertation's number of reruns per experiment.
pub const DEFAULT_RERUNS: usize = 50;

/// SplitMix64's increment γ = 2⁶⁴/φ (odd), the step of [`rerun_seeds`]; also
/// what callers multiply an index by to decorrelate seeds derived from one
/// rerun seed (e.g. one per fold).
pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 output function (a bijection on `u64`).
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seeds of `n` reruns derived from `base_seed`: the first `n` outputs of
/// SplitMix64 started at `base_seed` (see the module docs). Seed `i` does not
/// depend on `n`.
pub fn rerun_seeds(base_seed: u64, n: usize) -> Vec<u64> {
    (0..n as u64)
        .map(|i| mix(base_seed.wrapping_add(i.wrapping_add(1).wrapping_mul(GOLDEN_GAMMA))))
        .collect()
}

/// Runs `rerun(i, seed_i)` for `i` in `0..n`, in parallel on the rayon pool, and
/// returns the results in rerun order; `seed_i` is `rerun_seeds(base_seed, n)[i]`.
///
/// The result is deterministic as long as `rerun` depends only on its arguments
/// (e.g. builds its path with `params.with_seed(seed)`), whatever the number of
/// threads.
pub fn reruns<T, F>(n: usize, base_seed: u64, rerun: F) -> Vec<T>
where
    T: Send,
    F: Fn(usize, u64) -> T + Sync + Send,
{
    let seeds = rerun_seeds(base_seed, n);
    seeds
        .into_par_iter()
        .enumerate()
        .map(|(i, seed)| rerun(i, seed))
        .collect()
}

/// [`reruns`] for a fallible `rerun`: all results in rerun order, or the error
/// of the first failed rerun in rerun order (every rerun runs).
///
/// # Errors
///
/// An error returned by `rerun`.
pub fn try_reruns<T, E, F>(n: usize, base_seed: u64, rerun: F) -> Result<Vec<T>, E>
where
    T: Send,
    E: Send,
    F: Fn(usize, u64) -> Result<T, E> + Sync + Send,
{
    reruns(n, base_seed, rerun).into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_match_the_splitmix64_reference() {
        // First outputs of Vigna's splitmix64.c with x = 0 and x = 1.
        assert_eq!(
            rerun_seeds(0, 3),
            vec![
                0xE220_A839_7B1D_CDAF,
                0x6E78_9E6A_A1B9_65F4,
                0x06C4_5D18_8009_454F
            ]
        );
        assert_eq!(rerun_seeds(1, 1), vec![0x910A_2DEC_8902_5CC1]);
    }

    #[test]
    fn seeds_are_a_prefix_stable_distinct_stream() {
        let seeds = rerun_seeds(42, DEFAULT_RERUNS);
        assert_eq!(seeds.len(), 50);
        assert_eq!(&rerun_seeds(42, 10)[..], &seeds[..10]);
        let mut sorted = seeds.clone();
        sorted.sort_unstable();
        sorted.dedup();
        assert_eq!(sorted.len(), 50);
        // Adjacent base seeds share no seed.
        let next = rerun_seeds(43, DEFAULT_RERUNS);
        assert!(seeds.iter().all(|s| !next.contains(s)));
        assert!(rerun_seeds(u64::MAX, 2).len() == 2);
        assert!(rerun_seeds(7, 0).is_empty());
    }

    #[test]
    fn reruns_keep_rerun_order_and_are_deterministic() {
        let seeds = rerun_seeds(9, 64);
        let got = reruns(64, 9, |i, seed| (i, seed));
        let expected: Vec<(usize, u64)> = seeds.into_iter().enumerate().collect();
        assert_eq!(got, expected);
        assert_eq!(reruns(64, 9, |i, seed| (i, seed)), got);
    }

    #[test]
    fn try_reruns_collects_or_fails() {
        let ok: Result<Vec<usize>, String> = try_reruns(5, 0, |i, _| Ok(i * 2));
        assert_eq!(ok.unwrap(), vec![0, 2, 4, 6, 8]);
        let err: Result<Vec<usize>, String> = try_reruns(5, 0, |i, _| {
            if i == 3 {
                Err(format!("rerun {i}"))
            } else {
                Ok(i)
            }
        });
        assert_eq!(err.unwrap_err(), "rerun 3");
        // Several failures: the first in rerun order, whatever the threads.
        let err: Result<Vec<usize>, usize> =
            try_reruns(64, 0, |i, _| if i % 7 == 5 { Err(i) } else { Ok(i) });
        assert_eq!(err.unwrap_err(), 5);
    }
}
