//! "var" paths (§2.2.2 of the dissertation, ALGORITHMS.md §1.2): the patch length
//! changes from round to round, `δ_r = base·2^(r mod cycle_len)` windows, by default
//! 2, 4, 8, 16, 32, 2, 4, … so one path has both frequent and rare transitions.
//!
//! **Rounds.** Round `r` draws one patch of δ_r windows from every class, in a fresh
//! random class order (as A8's rounds). Before each round the construction checks
//! that every class can still supply a patch of δ_r; if one cannot, the path ends
//! there, so every round is complete. (Each class draws once per round and classes
//! do not share windows, so checking up front is the same as stopping at the first
//! class that fails, minus the incomplete round.) Note that the path stops at the
//! first round whose length some class cannot meet, even if shorter patches would
//! still fit in a later round. As with A8's rounds, the last patch of a round and
//! the first of the next may share a class.
//!
//! **Drawing a patch.** Each class keeps its free windows as intervals of
//! consecutive windows within one run (initially its maximal stretches in the
//! pool). A patch of length L is drawn by choosing uniformly among the class's
//! intervals with at least L free windows and cutting the patch from that
//! interval's **front**. Cutting from the front keeps the remainder a single
//! interval (no fragmentation into pieces too short for later rounds) and keeps
//! the draw simple to reproduce; randomness comes from the interval choice and the
//! class order. The choice is uniform over intervals, not over windows, so short
//! runs are drawn from as often as long ones while they last.
//!
//! Random numbers come from one `ChaCha8Rng::seed_from_u64(seed)`, drawn per round:
//! the class order shuffle, then one interval index per class in that order.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::pool::Stretch;
use super::{Path, PathError, VarPathParams, WindowPool};

/// Builds a var path with patch lengths cycling through
/// [`VarPathParams::patch_lens`].
///
/// # Errors
///
/// - [`PathError::InvalidParameter`] if `params` does not validate;
/// - [`PathError::NoCompleteBlock`] naming the first class (ascending) of the pool
///   whose longest stretch is shorter than `base`, i.e. which cannot supply even
///   the first round's patch.
pub fn var_path(pool: &WindowPool<'_>, params: &VarPathParams) -> Result<Path, PathError> {
    let lens = params.patch_lens()?;
    let groups = pool.stretches_by_class();
    if let Some(group) = groups.iter().find(|g| g.longest() < params.base) {
        return Err(PathError::NoCompleteBlock {
            class: group.class,
            patch_len: params.base,
            windows: group.windows(),
            longest: group.longest(),
        });
    }
    // Free intervals per class; exhausted intervals stay with len 0 and are never
    // candidates again (every patch length is ≥ 1).
    let mut free: Vec<Vec<Stretch>> = groups.into_iter().map(|g| g.stretches).collect();
    let mut rng = ChaCha8Rng::seed_from_u64(params.seed);
    let mut order: Vec<usize> = (0..free.len()).collect();
    let mut candidates: Vec<usize> = Vec::new();
    let mut path = Path::with_capacity(pool.len());
    for round in 0usize.. {
        let len = lens[round % lens.len()];
        if free
            .iter()
            .any(|intervals| intervals.iter().all(|s| s.len < len))
        {
            break;
        }
        order.shuffle(&mut rng);
        for &class in &order {
            let intervals = &mut free[class];
            candidates.clear();
            candidates.extend(
                intervals
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.len >= len)
                    .map(|(i, _)| i),
            );
            if candidates.is_empty() {
                // Unreachable after the check above; ending the path is the safe answer.
                return Ok(path);
            }
            let chosen = candidates[rng.random_range(0..candidates.len())];
            let interval = &mut intervals[chosen];
            path.push(Stretch {
                first: interval.first,
                len,
                class: interval.class,
                run: interval.run,
            });
            interval.first += len;
            interval.len -= len;
        }
    }
    Ok(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_cycle_and_rounds_are_complete() {
        // Two classes, one long run each: 2+4+8 = 14 windows fit, 14+16 do not.
        let labels: Vec<u32> = [vec![0; 20], vec![1; 20]].concat();
        let runs: Vec<u32> = [vec![0; 20], vec![1; 20]].concat();
        let indices: Vec<usize> = (0..40).collect();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let path = var_path(&pool, &VarPathParams::default()).unwrap();
        let lens: Vec<usize> = path.patches().iter().map(|p| p.len).collect();
        assert_eq!(lens, vec![2, 2, 4, 4, 8, 8]);
        for round in path.patches().chunks(2) {
            assert_ne!(round[0].class, round[1].class);
        }
        // Cut from the front: class 0's patches are 0..2, 2..6, 6..14 in time.
        let mut class0: Vec<(usize, usize)> = path
            .patches()
            .iter()
            .filter(|p| p.class == 0)
            .map(|p| (path.windows()[p.start], p.len))
            .collect();
        class0.sort_unstable();
        assert_eq!(class0, vec![(0, 2), (2, 4), (6, 8)]);
    }

    #[test]
    fn cycle_wraps_back_to_base() {
        // base 1, cycle 2: lengths 1, 2, 1, 2, …; 6 windows per class = 2 cycles.
        let labels: Vec<u32> = [vec![0; 6], vec![1; 6]].concat();
        let runs = labels.clone();
        let indices: Vec<usize> = (0..12).collect();
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let params = VarPathParams {
            base: 1,
            cycle_len: 2,
            seed: 5,
        };
        let path = var_path(&pool, &params).unwrap();
        let lens: Vec<usize> = path.patches().iter().map(|p| p.len).collect();
        assert_eq!(lens, vec![1, 1, 2, 2, 1, 1, 2, 2]);
        assert_eq!(path.len(), 12);
    }

    #[test]
    fn class_too_short_for_the_base_is_an_error() {
        let labels = [0, 0, 0, 1];
        let runs = [0, 0, 0, 1];
        let indices = [0, 1, 2, 3];
        let pool = WindowPool::new(&labels, &runs, &indices).unwrap();
        let err = var_path(&pool, &VarPathParams::default()).unwrap_err();
        assert!(
            matches!(
                err,
                PathError::NoCompleteBlock {
                    class: 1,
                    patch_len: 2,
                    windows: 1,
                    longest: 1
                }
            ),
            "{err:?}"
        );
    }

    #[test]
    fn invalid_params_are_rejected_before_use() {
        let labels = [0, 0];
        let indices = [0, 1];
        let pool = WindowPool::new(&labels, &labels, &indices).unwrap();
        let params = VarPathParams {
            cycle_len: 0,
            ..Default::default()
        };
        assert!(matches!(
            var_path(&pool, &params),
            Err(PathError::InvalidParameter {
                field: "cycle_len",
                ..
            })
        ));
    }
}
