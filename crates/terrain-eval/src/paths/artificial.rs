//! Artificial constant-distance paths (§2.2.2 of the dissertation, ALGORITHMS.md
//! §1.2, A6, A7, A8): every patch is δ consecutive windows of one class.
//!
//! **Blocks (A7).** Each class's pool windows are cut into maximal stretches of
//! consecutive windows of one run (a stretch also ends where the pool has a gap or
//! the label changes). Each stretch is split from its first window into
//! `⌊len/δ⌋` non-overlapping blocks of δ windows; the tail of fewer than δ windows
//! is **dropped**. Why drop instead of joining it to the next run's head: a patch
//! stands for δ seconds of uninterrupted driving on one surface, so it must be
//! physically consecutive; a block spanning two runs would hide an artificial join
//! (a step in tilt, speed and time of day, see the BorealTC README caveat 1) inside
//! a patch, where the evaluation counts no transition. The cost is at most δ − 1
//! unused windows per stretch.
//!
//! **Order (A8).** The blocks of each class are shuffled with the seed; then
//! [`Construction::Rounds`] pops one block per class per round in a fresh random
//! class order and stops when any class runs out (every round complete), while
//! [`Construction::GlobalShuffle`] shuffles all blocks of all classes together and
//! uses every one.
//!
//! With `Rounds`, the last patch of a round and the first of the next share a
//! class with probability 1/k, which makes a 2δ dwell without a transition; the
//! dissertation does not say whether it prevented this, so neither does this code
//! (count transitions with [`Path::transitions`], not patches).
//!
//! Random numbers come from one `ChaCha8Rng::seed_from_u64(seed)`, drawn in this
//! order: the per-class block shuffles (ascending class), then the round class
//! orders (or the global shuffle). So a seed fixes the path on every platform.

use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::pool::Stretch;
use super::{ArtificialPathParams, Construction, Path, PathError, WindowPool};

/// Builds a constant-distance path of patches of `params.patch_len` windows.
///
/// With [`Construction::Rounds`] the path has as many rounds of one patch per class
/// as the class with the fewest blocks has blocks, so `rounds · classes · δ` windows.
///
/// # Errors
///
/// - [`PathError::InvalidParameter`] if `params` does not validate;
/// - [`PathError::NoCompleteBlock`] naming the first class (ascending) of the pool
///   that has no stretch of δ consecutive windows.
pub fn artificial_path(
    pool: &WindowPool<'_>,
    params: &ArtificialPathParams,
) -> Result<Path, PathError> {
    params.validate()?;
    let delta = params.patch_len;
    let groups = pool.stretches_by_class();
    let mut blocks: Vec<Vec<Stretch>> = Vec::with_capacity(groups.len());
    for group in &groups {
        let class_blocks: Vec<Stretch> = group
            .stretches
            .iter()
            .flat_map(|s| {
                (0..s.len / delta).map(move |b| Stretch {
                    first: s.first + b * delta,
                    len: delta,
                    class: s.class,
                    run: s.run,
                })
            })
            .collect();
        if class_blocks.is_empty() {
            return Err(PathError::NoCompleteBlock {
                class: group.class,
                patch_len: delta,
                windows: group.windows(),
                longest: group.longest(),
            });
        }
        blocks.push(class_blocks);
    }

    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    for class_blocks in &mut blocks {
        class_blocks.shuffle(&mut rng);
    }
    match params.construction {
        Construction::Rounds => {
            let rounds = blocks.iter().map(Vec::len).min().unwrap_or(0);
            let mut path = Path::with_capacity(rounds * blocks.len() * delta);
            let mut order: Vec<usize> = (0..blocks.len()).collect();
            for _ in 0..rounds {
                order.shuffle(&mut rng);
                for &class in &order {
                    if let Some(block) = blocks[class].pop() {
                        path.push(block);
                    }
                }
            }
            Ok(path)
        }
        Construction::GlobalShuffle => {
            let mut all: Vec<Stretch> = blocks.into_iter().flatten().collect();
            all.shuffle(&mut rng);
            let mut path = Path::with_capacity(all.len() * delta);
            for block in all {
                path.push(block);
            }
            Ok(path)
        }
    }
}

/// Patch length δ = ⌈dist / v⌉ windows for a travel distance `dist_m` (m) at speed
/// `speed_mps` (m/s), one window being one second of travel (ALGORITHMS.md §1.2).
///
/// `dist_m = 0` gives δ = 1 ("a transition after every measurement", A6). A
/// quotient within a relative 1e-9 of an integer counts as that integer, because
/// speeds such as 0.1 m/s are not exact in binary (1.1 / 0.1 = 11.000000000000002
/// must give 11, not 12).
///
/// # Errors
///
/// [`PathError::InvalidParameter`] naming `dist_m` if it is negative or not finite,
/// or `speed_mps` if it is not finite and positive, or `dist_m` if δ overflows.
pub fn patch_len_for_distance(dist_m: f64, speed_mps: f64) -> Result<usize, PathError> {
    if !dist_m.is_finite() || dist_m < 0.0 {
        return Err(PathError::invalid(
            "dist_m",
            dist_m,
            "the travel distance must be finite and ≥ 0 m",
        ));
    }
    if !speed_mps.is_finite() || speed_mps <= 0.0 {
        return Err(PathError::invalid(
            "speed_mps",
            speed_mps,
            "the speed must be finite and > 0 m/s",
        ));
    }
    let quotient = dist_m / speed_mps;
    let nearest = quotient.round();
    let windows = if (quotient - nearest).abs() <= 1e-9 * nearest.max(1.0) {
        nearest
    } else {
        quotient.ceil()
    };
    // Exclusive bound: usize::MAX as f64 rounds up to 2^64, which does not fit.
    if !windows.is_finite() || windows >= usize::MAX as f64 {
        return Err(PathError::invalid(
            "dist_m",
            dist_m,
            "dist / speed overflows the patch length",
        ));
    }
    // Saturating float-to-int cast of a finite value in range.
    Ok((windows as usize).max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two runs of class 0 (lengths 5 and 3) and one of class 1 (length 8).
    fn pool_data() -> (Vec<u32>, Vec<u32>, Vec<usize>) {
        let labels = vec![0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 1, 1, 1];
        let runs = vec![0, 0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 2, 2, 2, 2, 2];
        let indices = (0..labels.len()).collect();
        (labels, runs, indices)
    }

    #[test]
    fn blocks_stay_inside_runs_and_tails_are_dropped() {
        let (labels, runs, indices) = pool_data();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let params = ArtificialPathParams {
            patch_len: 2,
            construction: Construction::GlobalShuffle,
            seed: 3,
        };
        let path = artificial_path(&pool, &params).unwrap();
        // class 0: run 0 gives blocks {0,1},{2,3} (4 dropped), run 1 gives {5,6}
        // (7 dropped); class 1: {8,9},{10,11},{12,13},{14,15}.
        let mut firsts: Vec<usize> = path
            .patches()
            .iter()
            .map(|p| path.windows()[p.start])
            .collect();
        firsts.sort_unstable();
        assert_eq!(firsts, vec![0, 2, 5, 8, 10, 12, 14]);
        assert!(!path.windows().contains(&4) && !path.windows().contains(&7));
    }

    #[test]
    fn rounds_stop_when_a_class_runs_out() {
        let (labels, runs, indices) = pool_data();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let params = ArtificialPathParams {
            patch_len: 3,
            ..Default::default()
        };
        // class 0 has blocks {0,1,2} and {5,6,7}; class 1 has {8,9,10}, {11,12,13}
        // (14, 15 dropped).
        let path = artificial_path(&pool, &params).unwrap();
        assert_eq!(path.patches().len(), 4);
        for round in path.patches().chunks(2) {
            assert_ne!(round[0].class, round[1].class);
        }
        let params = ArtificialPathParams {
            patch_len: 4,
            ..Default::default()
        };
        // class 0 has 1 block ({0..3}), class 1 has 2 ({8..11}, {12..15}): class 0
        // runs out after one round.
        let path = artificial_path(&pool, &params).unwrap();
        assert_eq!(path.len(), 8);
        assert_eq!(path.patches().len(), 2);
    }

    #[test]
    fn class_without_a_complete_block_is_an_error() {
        let (labels, runs, indices) = pool_data();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let params = ArtificialPathParams {
            patch_len: 6,
            ..Default::default()
        };
        let err = artificial_path(&pool, &params).unwrap_err();
        assert!(
            matches!(
                err,
                PathError::NoCompleteBlock {
                    class: 0,
                    patch_len: 6,
                    windows: 8,
                    longest: 5
                }
            ),
            "{err:?}"
        );
        let msg = err.to_string();
        assert!(
            msg.contains("class 0") && msg.contains("patch length 6"),
            "{msg}"
        );
    }

    #[test]
    fn invalid_params_are_rejected_before_use() {
        let (labels, runs, indices) = pool_data();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let params = ArtificialPathParams {
            patch_len: 0,
            ..Default::default()
        };
        assert!(matches!(
            artificial_path(&pool, &params),
            Err(PathError::InvalidParameter {
                field: "patch_len",
                ..
            })
        ));
    }

    #[test]
    fn patch_len_for_distance_matches_the_thesis() {
        // ALGORITHMS.md §1.2: dist = 2 m gives δ = 10, 5, 4 at 0.2, 0.4, 0.6 m/s.
        assert_eq!(patch_len_for_distance(2.0, 0.2).unwrap(), 10);
        assert_eq!(patch_len_for_distance(2.0, 0.4).unwrap(), 5);
        assert_eq!(patch_len_for_distance(2.0, 0.6).unwrap(), 4);
        assert_eq!(patch_len_for_distance(32.0, 0.6).unwrap(), 54);
        // A6: dist = 0 means a transition after every window.
        assert_eq!(patch_len_for_distance(0.0, 0.4).unwrap(), 1);
        // Binary rounding must not add a window.
        assert_eq!(patch_len_for_distance(1.1, 0.1).unwrap(), 11);
    }

    #[test]
    fn patch_len_for_distance_rejects_bad_inputs() {
        for (dist, speed, field) in [
            (-1.0, 0.2, "dist_m"),
            (f64::NAN, 0.2, "dist_m"),
            (2.0, 0.0, "speed_mps"),
            (2.0, -0.2, "speed_mps"),
            (2.0, f64::INFINITY, "speed_mps"),
            (1e300, 1e-300, "dist_m"),
        ] {
            match patch_len_for_distance(dist, speed) {
                Err(PathError::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{dist} m at {speed} m/s: {other:?}"),
            }
        }
    }
}
