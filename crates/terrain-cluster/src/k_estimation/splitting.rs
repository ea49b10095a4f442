//! The round loop that x-means and g-means share (ALGORITHMS.md §9.4): start
//! from one centre (the data mean), run k-means from the current centres, ask
//! each cluster whether it splits, split the ones that want to (highest score
//! first, ties to the lower cluster, at most up to `k_max` clusters), and stop
//! when no cluster splits. The two methods differ only in the per-cluster test
//! (a BIC gain or an Anderson–Darling statistic) and in what a round records.

use terrain_math::CheckError;

use super::error::{KError, check_matrix, invalid};
use crate::{KMeans, KMeansInit, KMeansParams};

/// What the loop found: the last k-means run, one record per round, and
/// whether `k_max` stopped a split.
pub(crate) struct Splitting<R> {
    pub kmeans: KMeans,
    pub rounds: Vec<R>,
    pub capped: bool,
}

/// Runs the loop on the row-major `n × d` matrix `x`.
///
/// `tests(round, kmeans, members)` gives, per cluster j, `Some((score, the
/// two child centres))` if cluster j wants to split, and the round's
/// information `I`; `record(k, info, splits)` makes the round's record.
///
/// Errors: a bad matrix, `k_max` = 0, no rows (named `what`), and whatever
/// k-means or `tests` return.
#[allow(clippy::type_complexity)]
pub(crate) fn split_rounds<I, R>(
    what: &'static str,
    x: &[f64],
    d: usize,
    k_max: usize,
    kmeans_max_iter: usize,
    mut tests: impl FnMut(u64, &KMeans, &[Vec<usize>]) -> (Vec<Option<(f64, Vec<f64>)>>, I),
    mut record: impl FnMut(usize, I, usize) -> R,
) -> Result<Splitting<R>, KError> {
    let n = check_matrix(x, d)?;
    if k_max == 0 {
        return Err(invalid("k_max", 0, "must be at least 1"));
    }
    if n == 0 {
        return Err(KError::Check(CheckError::TooFewRows {
            what,
            got: 0,
            needed: 1,
        }));
    }
    let mut centres = mean_row(x, d);
    let mut rounds = Vec::new();
    let mut capped = false;
    loop {
        let km = kmeans_from(x, d, centres, kmeans_max_iter)?;
        let k = km.k();
        let members = members_of(&km.labels, k);
        let (candidates, info) = tests(rounds.len() as u64, &km, &members);
        let mut split: Vec<(usize, f64)> = candidates
            .iter()
            .enumerate()
            .filter_map(|(j, t)| t.as_ref().map(|(s, _)| (j, *s)))
            .collect();
        // Highest score first, ties to the lower cluster.
        split.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        let room = k_max.saturating_sub(k);
        if split.len() > room {
            capped = true;
            split.truncate(room);
        }
        rounds.push(record(k, info, split.len()));
        if split.is_empty() {
            return Ok(Splitting {
                kmeans: km,
                rounds,
                capped,
            });
        }
        let mut next = Vec::with_capacity((k + split.len()) * d);
        for (j, t) in candidates.iter().enumerate() {
            match t {
                Some((_, children)) if split.iter().any(|&(s, _)| s == j) => {
                    next.extend_from_slice(children)
                }
                _ => next.extend_from_slice(km.centre(j)),
            }
        }
        centres = next;
    }
}

/// k-means from the given centres (k = their number), at most `max_iter`
/// steps.
pub(crate) fn kmeans_from(
    x: &[f64],
    d: usize,
    centres: Vec<f64>,
    max_iter: usize,
) -> Result<KMeans, KError> {
    let k = centres.len() / d;
    let p = KMeansParams {
        max_iter,
        ..KMeansParams::new(k).with_init(KMeansInit::Given(centres))
    };
    Ok(KMeans::fit(x, d, &p)?)
}

/// The mean of the rows (the zero vector for no rows).
pub(crate) fn mean_row(x: &[f64], d: usize) -> Vec<f64> {
    let n = (x.len() / d).max(1) as f64;
    let mut m = vec![0.0; d];
    for row in x.chunks_exact(d) {
        m.iter_mut().zip(row).for_each(|(a, b)| *a += b);
    }
    m.iter_mut().for_each(|a| *a /= n);
    m
}

/// The rows of each cluster `0..k`, ascending.
pub(crate) fn members_of(labels: &[u32], k: usize) -> Vec<Vec<usize>> {
    let mut m = vec![Vec::new(); k];
    for (i, &l) in labels.iter().enumerate() {
        if let Some(v) = m.get_mut(l as usize) {
            v.push(i);
        }
    }
    m
}
