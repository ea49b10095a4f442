//! Kraskov–Stögbauer–Grassberger mutual information (ALGORITHMS.md §8.2,
//! dissertation §8.2.1), in nats.
//!
//! **Continuous–continuous, KSG algorithm 1.** In the joint space z = (x, y)
//! with the max-norm, ε_i/2 is the distance from z_i to its k-th nearest
//! neighbour (self excluded). Then
//! n_x(i) = #{j ≠ i : ‖x_i − x_j‖_∞ < ε_i/2}, n_y(i) likewise, and
//! I = ψ(k) − ⟨ψ(n_x + 1) + ψ(n_y + 1)⟩ + ψ(N).
//! E33: the counts use the strict "<" of algorithm 1 (the thesis prints "≤",
//! which mixes in algorithm 2).
//!
//! **Continuous feature vs discrete labels (Ross 2014).** For point i with
//! label c_i, k_i = min(k, N_{c_i} − 1), r_i is the distance to its k_i-th
//! neighbour *within its label*, m_i = #{j : |x_i − x_j| < r_i} over all
//! points (i itself included), and
//! I = ψ(N) + ⟨ψ(k_i)⟩ − ⟨ψ(N_{c_i})⟩ − ⟨ψ(m_i)⟩, where points whose label is
//! unique are dropped first (N counts the rest). This is KSG-1 with the labels
//! infinitely far apart in the y-norm. A42: k = 3, scikit-learn's default.
//!
//! Both follow scikit-learn 1.9.1's private `_compute_mi_cc` / `_compute_mi_cd`
//! (`sklearn/feature_selection/_mutual_info.py`) exactly, including two
//! details: the strict inequality is evaluated as `distance ≤ nextafter(r, 0)`
//! (strict for r > 0; at r = 0, i.e. duplicated points, it counts the
//! duplicates, so that m_i ≥ 1 and no ψ(0) = −∞ appears), and a negative
//! estimate is clipped to 0 ([`KsgParams::clip_negative`]). No jitter is added
//! (the public `mutual_info_*` functions add 1e-10-scale noise; the oracle
//! fixtures are tie-free instead).
//!
//! E34: ψ(1) = −γ (the thesis's recursion prints +γ); ψ is
//! `statrs::function::gamma::digamma`.
//!
//! The neighbour searches are exact: points are sorted by their first
//! coordinate, and a search scans outwards from the query and stops as soon as
//! the first-coordinate gap alone exceeds the current k-th distance (the
//! max-norm is at least that gap). For the 1-D features of feature selection
//! this is O(k) per query after an O(n log n) sort, and the radius counts are
//! two binary searches.

use rayon::prelude::*;
use statrs::function::gamma::digamma;
use terrain_math::CheckError;

use super::error::{SelectionError, check_len, check_matrix, invalid};

/// The thesis's and scikit-learn's neighbour count k (A42).
pub const DEFAULT_KSG_NEIGHBOURS: usize = 3;

/// Parameters of [`KsgMutualInformation`]. Defaults: k = 3 (A42), negative
/// estimates clipped to 0 (as scikit-learn does).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KsgParams {
    /// Neighbour count k, ≥ 1.
    pub k: usize,
    /// Replace a negative estimate by 0 (true MI is non-negative; a negative
    /// estimate means "about 0").
    pub clip_negative: bool,
}

impl Default for KsgParams {
    fn default() -> Self {
        Self {
            k: DEFAULT_KSG_NEIGHBOURS,
            clip_negative: true,
        }
    }
}

impl KsgParams {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SelectionError> {
        if self.k == 0 {
            return Err(invalid(
                "k",
                0,
                "the KSG neighbour count must be at least 1",
            ));
        }
        Ok(())
    }
}

/// The KSG estimator with validated parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KsgMutualInformation {
    params: KsgParams,
}

impl KsgMutualInformation {
    /// Validates `params`.
    pub fn new(params: KsgParams) -> Result<Self, SelectionError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters.
    pub fn params(&self) -> KsgParams {
        self.params
    }

    /// I(X; Y) of the row-major `n × dx` matrix `x` and `n × dy` matrix `y`
    /// (KSG algorithm 1, max-norm in both spaces), in nats.
    ///
    /// Errors: bad matrices, different row counts, n ≤ k.
    pub fn continuous(
        &self,
        x: &[f64],
        dx: usize,
        y: &[f64],
        dy: usize,
    ) -> Result<f64, SelectionError> {
        let n = check_matrix("KSG x", x, dx)?;
        check_len("KSG y rows", check_matrix("KSG y", y, dy)?, n)?;
        let k = self.params.k;
        if n <= k {
            return Err(SelectionError::Check(CheckError::TooFewRows {
                what: "KSG (continuous)",
                got: n,
                needed: k + 1,
            }));
        }
        let dz = dx + dy;
        let mut z = Vec::with_capacity(n * dz);
        for (rx, ry) in x.chunks_exact(dx).zip(y.chunks_exact(dy)) {
            z.extend_from_slice(rx);
            z.extend_from_slice(ry);
        }
        let joint = SortedPoints::new(&z, dz);
        let xs = SortedPoints::new(x, dx);
        let ys = SortedPoints::new(y, dy);
        let terms: Vec<f64> = (0..n)
            .into_par_iter()
            .map(|i| {
                let r = below(joint.kth_distance(i, k));
                // Counts include i itself: n_x + 1 and n_y + 1 directly.
                let nx1 = xs.count_within(i, r);
                let ny1 = ys.count_within(i, r);
                digamma(nx1 as f64) + digamma(ny1 as f64)
            })
            .collect();
        let mean = terms.iter().sum::<f64>() / n as f64;
        let mi = digamma(n as f64) + digamma(k as f64) - mean;
        Ok(self.clip(mi))
    }

    /// I(c; labels) of the continuous feature `c` (one value per row) and the
    /// discrete `labels` (Ross / scikit-learn `_compute_mi_cd` form), in nats.
    ///
    /// Errors: a non-finite value, different lengths, or no label held by two
    /// or more rows.
    pub fn continuous_discrete(&self, c: &[f64], labels: &[u32]) -> Result<f64, SelectionError> {
        let groups = LabelGroups::new(labels)?;
        self.continuous_discrete_grouped(c, &groups)
    }

    /// [`continuous_discrete`](Self::continuous_discrete) for every column of
    /// the row-major `n × d` matrix `x` against the same labels, in parallel.
    pub fn per_column(
        &self,
        x: &[f64],
        d: usize,
        labels: &[u32],
    ) -> Result<Vec<f64>, SelectionError> {
        let n = check_matrix("feature matrix", x, d)?;
        check_len("labels", labels.len(), n)?;
        let groups = LabelGroups::new(labels)?;
        (0..d)
            .into_par_iter()
            .map(|j| {
                let col: Vec<f64> = x.iter().skip(j).step_by(d).copied().collect();
                self.continuous_discrete_grouped(&col, &groups)
            })
            .collect()
    }

    /// [`per_column`](Self::per_column) for the columns `columns` of the
    /// row-major `n × d` matrix `x`, whose columns were sorted once in
    /// `sorted` ([`SortedColumns::new`] of the same `x`). Equal to
    /// `per_column` of those columns gathered, bit for bit: the sorted orders
    /// of the label groups and of the kept rows are the global order filtered
    /// (a stable filter of an order by (value, row) is the order by (value,
    /// row) of the subset), so every search sees the same points in the same
    /// order. Saves the two sorts per column and estimate, which add up when
    /// the same columns are ranked against many labellings (MI backward at
    /// every candidate k).
    pub(crate) fn per_column_sorted(
        &self,
        x: &[f64],
        d: usize,
        sorted: &SortedColumns,
        columns: &[usize],
        labels: &[u32],
    ) -> Result<Vec<f64>, SelectionError> {
        let n = check_matrix("feature matrix", x, d)?;
        check_len("labels", labels.len(), n)?;
        check_len("sorted columns (rows)", sorted.n, n)?;
        check_len("sorted columns (columns)", sorted.order.len(), d)?;
        if let Some(&c) = columns.iter().find(|&&c| c >= d) {
            return Err(SelectionError::ColumnOutOfRange {
                what: "feature matrix",
                column: c,
                columns: d,
            });
        }
        let groups = LabelGroups::new(labels)?;
        columns
            .par_iter()
            .map(|&j| {
                let col: Vec<f64> = x.iter().skip(j).step_by(d).copied().collect();
                self.continuous_discrete_ordered(&col, &groups, Some(&sorted.order[j]))
            })
            .collect()
    }

    fn continuous_discrete_grouped(
        &self,
        c: &[f64],
        groups: &LabelGroups,
    ) -> Result<f64, SelectionError> {
        self.continuous_discrete_ordered(c, groups, None)
    }

    /// The Ross estimator; `order`, if given, is the rows sorted by (value,
    /// row), from which the sorted group and kept orders are filtered instead
    /// of sorted.
    fn continuous_discrete_ordered(
        &self,
        c: &[f64],
        groups: &LabelGroups,
        order: Option<&[u32]>,
    ) -> Result<f64, SelectionError> {
        let n = check_matrix("KSG feature", c, 1)?;
        check_len("labels", groups.n, n)?;
        // Per group, its members' positions (local indices) in value order.
        let group_orders: Option<Vec<Vec<usize>>> = order.map(|order| {
            let mut local_of = vec![0usize; n];
            for members in &groups.members {
                for (local, &i) in members.iter().enumerate() {
                    local_of[i] = local;
                }
            }
            let mut orders: Vec<Vec<usize>> = groups
                .members
                .iter()
                .map(|m| Vec::with_capacity(m.len()))
                .collect();
            for &i in order {
                let i = i as usize;
                orders[groups.group_of[i]].push(local_of[i]);
            }
            orders
        });
        // Radius and k_i per kept point, from the neighbours within its label.
        let mut radius = vec![0.0; n];
        let mut k_of = vec![0usize; n];
        for (g, members) in groups.members.iter().enumerate() {
            if members.len() < 2 {
                continue;
            }
            let k = self.params.k.min(members.len() - 1);
            let vals: Vec<f64> = members.iter().map(|&i| c[i]).collect();
            let sorted = match &group_orders {
                Some(orders) => SortedPoints::from_order(&vals, 1, orders[g].clone()),
                None => SortedPoints::new(&vals, 1),
            };
            for (local, &i) in members.iter().enumerate() {
                radius[i] = below(sorted.kth_distance(local, k));
                k_of[i] = k;
            }
        }
        let kept: Vec<usize> = (0..n).filter(|&i| k_of[i] > 0).collect();
        if kept.is_empty() {
            return Err(SelectionError::Check(CheckError::TooFewRows {
                what: "KSG (continuous vs labels: rows whose label occurs at least twice)",
                got: 0,
                needed: 2,
            }));
        }
        let vals: Vec<f64> = kept.iter().map(|&i| c[i]).collect();
        let all = match order {
            Some(order) => {
                // Kept rows are ascending, so a row's local index is its rank
                // among the kept rows.
                let mut local_of = vec![usize::MAX; n];
                for (local, &i) in kept.iter().enumerate() {
                    local_of[i] = local;
                }
                let kept_order: Vec<usize> = order
                    .iter()
                    .map(|&i| local_of[i as usize])
                    .filter(|&l| l != usize::MAX)
                    .collect();
                SortedPoints::from_order(&vals, 1, kept_order)
            }
            None => SortedPoints::new(&vals, 1),
        };
        let terms: Vec<f64> = kept
            .par_iter()
            .enumerate()
            .map(|(local, &i)| {
                let m = all.count_within(local, radius[i]);
                digamma(k_of[i] as f64) - digamma(groups.size_of(i) as f64) - digamma(m as f64)
            })
            .collect();
        let nk = kept.len() as f64;
        let mi = digamma(nk) + terms.iter().sum::<f64>() / nk;
        Ok(self.clip(mi))
    }

    fn clip(&self, mi: f64) -> f64 {
        if self.params.clip_negative {
            mi.max(0.0)
        } else {
            mi
        }
    }
}

/// Every column of a row-major matrix sorted once: per column, the rows by
/// ascending (value, row), for [`KsgMutualInformation::per_column_sorted`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct SortedColumns {
    n: usize,
    order: Vec<Vec<u32>>,
}

impl SortedColumns {
    /// Sorts the columns of the row-major `n × d` matrix `x` (d ≥ 1, n below
    /// 2³²), in parallel.
    pub(crate) fn new(x: &[f64], d: usize) -> Result<Self, SelectionError> {
        let n = check_matrix("feature matrix", x, d)?;
        if u32::try_from(n).is_err() {
            return Err(invalid("rows", n, "at most u32::MAX rows"));
        }
        let order = (0..d)
            .into_par_iter()
            .map(|j| {
                let mut o: Vec<u32> = (0..n as u32).collect();
                o.sort_by(|&a, &b| {
                    x[a as usize * d + j]
                        .total_cmp(&x[b as usize * d + j])
                        .then(a.cmp(&b))
                });
                o
            })
            .collect();
        Ok(Self { n, order })
    }
}

/// Rows grouped by label.
struct LabelGroups {
    n: usize,
    /// Members of each distinct label (ascending row order), labels in
    /// ascending order.
    members: Vec<Vec<usize>>,
    /// Index into `members` of each row.
    group_of: Vec<usize>,
}

impl LabelGroups {
    fn new(labels: &[u32]) -> Result<Self, SelectionError> {
        if labels.is_empty() {
            return Err(SelectionError::Check(CheckError::TooFewRows {
                what: "KSG (continuous vs labels)",
                got: 0,
                needed: 2,
            }));
        }
        let mut distinct: Vec<u32> = labels.to_vec();
        distinct.sort_unstable();
        distinct.dedup();
        let mut members = vec![Vec::new(); distinct.len()];
        let mut group_of = Vec::with_capacity(labels.len());
        for (i, l) in labels.iter().enumerate() {
            // `distinct` holds every label, so the search always succeeds.
            let g = distinct.binary_search(l).unwrap_or(0);
            members[g].push(i);
            group_of.push(g);
        }
        Ok(Self {
            n: labels.len(),
            members,
            group_of,
        })
    }

    fn size_of(&self, i: usize) -> usize {
        self.members[self.group_of[i]].len()
    }
}

/// The largest float below `r` towards 0 (`numpy.nextafter(r, 0)`), for r ≥ 0.
/// `distance ≤ below(r)` is `distance < r` for r > 0.
fn below(r: f64) -> f64 {
    if r > 0.0 {
        f64::from_bits(r.to_bits() - 1)
    } else {
        r
    }
}

/// Points sorted by their first coordinate, for exact max-norm searches.
///
/// Not `terrain_math::ExactKnn`: KSG needs the max-norm (the Euclidean search
/// ranks by Σ(a − b)², which orders neighbours differently), k-th distances
/// within a label group, and radius *counts* (`distance ≤ nextafter(r, 0)`),
/// which on sorted 1-D keys are two binary searches; none of that is a
/// k-nearest query of the Euclidean index.
struct SortedPoints<'a> {
    data: &'a [f64],
    dims: usize,
    /// Point indices by ascending first coordinate (ties by index).
    order: Vec<usize>,
    /// First coordinates in that order.
    keys: Vec<f64>,
    /// Position of each point in `order`.
    rank: Vec<usize>,
}

impl<'a> SortedPoints<'a> {
    fn new(data: &'a [f64], dims: usize) -> Self {
        let n = data.len() / dims;
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| data[a * dims].total_cmp(&data[b * dims]).then(a.cmp(&b)));
        Self::from_order(data, dims, order)
    }

    /// From `order`, the point indices by ascending (first coordinate,
    /// index), as [`new`](Self::new) sorts them.
    fn from_order(data: &'a [f64], dims: usize, order: Vec<usize>) -> Self {
        let n = data.len() / dims;
        debug_assert_eq!(order.len(), n);
        let keys = order.iter().map(|&i| data[i * dims]).collect();
        let mut rank = vec![0; n];
        for (p, &i) in order.iter().enumerate() {
            rank[i] = p;
        }
        Self {
            data,
            dims,
            order,
            keys,
            rank,
        }
    }

    fn point(&self, i: usize) -> &[f64] {
        &self.data[i * self.dims..(i + 1) * self.dims]
    }

    /// Max-norm distance between points a and b.
    fn distance(&self, a: usize, b: usize) -> f64 {
        self.point(a)
            .iter()
            .zip(self.point(b))
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max)
    }

    /// Distance from point i to its k-th nearest other point (1 ≤ k < n).
    fn kth_distance(&self, i: usize, k: usize) -> f64 {
        let n = self.order.len();
        let p = self.rank[i];
        let key = self.keys[p];
        // The k smallest distances so far, ascending.
        let mut best: Vec<f64> = Vec::with_capacity(k + 1);
        let (mut left, mut right) = (p, p + 1);
        loop {
            let gap_left = if left > 0 {
                (key - self.keys[left - 1]).abs()
            } else {
                f64::INFINITY
            };
            let gap_right = if right < n {
                (self.keys[right] - key).abs()
            } else {
                f64::INFINITY
            };
            let (gap, take_left) = if gap_left <= gap_right {
                (gap_left, true)
            } else {
                (gap_right, false)
            };
            if gap == f64::INFINITY {
                break;
            }
            if best.len() == k && gap >= best[k - 1] {
                break;
            }
            let j = if take_left {
                left -= 1;
                self.order[left]
            } else {
                right += 1;
                self.order[right - 1]
            };
            let dist = self.distance(i, j);
            let at = best.partition_point(|&b| b <= dist);
            if at < k {
                best.insert(at, dist);
                best.truncate(k);
            }
        }
        best.last().copied().unwrap_or(0.0)
    }

    /// #{j : ‖z_i − z_j‖_∞ ≤ r}, i itself included.
    fn count_within(&self, i: usize, r: f64) -> usize {
        let p = self.rank[i];
        let key = self.keys[p];
        // Both predicates hold on a prefix of the ascending keys, because the
        // rounded differences are monotone in the key; so the boundaries are
        // unique, and a search outwards from i's own position finds the ones
        // a binary search over all keys finds, in O(log count) steps.
        let lo = partition_point_near(&self.keys, p, |v| v < key && key - v > r);
        let hi = partition_point_near(&self.keys, p, |v| v <= key || v - key <= r);
        if self.dims == 1 {
            hi - lo
        } else {
            self.order[lo..hi]
                .iter()
                .filter(|&&j| self.distance(i, j) <= r)
                .count()
        }
    }
}

/// `keys.partition_point(pred)` for a predicate that holds on a prefix,
/// found by galloping outwards from `hint` (then bisecting the last bracket).
fn partition_point_near(keys: &[f64], hint: usize, pred: impl Fn(f64) -> bool) -> usize {
    let n = keys.len();
    let hint = hint.min(n);
    let mut step = 1;
    if hint < n && pred(keys[hint]) {
        // The boundary is right of hint; pred holds at lo − 1.
        let mut lo = hint + 1;
        loop {
            let probe = lo + step - 1;
            if probe >= n {
                return lo + keys[lo..].partition_point(|&v| pred(v));
            }
            if pred(keys[probe]) {
                lo = probe + 1;
                step *= 2;
            } else {
                return lo + keys[lo..probe].partition_point(|&v| pred(v));
            }
        }
    }
    // The boundary is at or left of hint; pred fails at hi (or hi = n).
    let mut hi = hint;
    loop {
        if hi < step {
            return keys[..hi].partition_point(|&v| pred(v));
        }
        let probe = hi - step;
        if pred(keys[probe]) {
            return probe + 1 + keys[probe + 1..hi].partition_point(|&v| pred(v));
        }
        hi = probe;
        step *= 2;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_data::lcg;

    /// Brute-force KSG-1, the oracle of the sorted searches.
    fn brute_cc(x: &[f64], dx: usize, y: &[f64], dy: usize, k: usize) -> f64 {
        let n = x.len() / dx;
        let cheb = |a: &[f64], b: &[f64]| {
            a.iter()
                .zip(b)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f64::max)
        };
        let mut acc = 0.0;
        for i in 0..n {
            let xi = &x[i * dx..(i + 1) * dx];
            let yi = &y[i * dy..(i + 1) * dy];
            let mut d: Vec<f64> = (0..n)
                .filter(|&j| j != i)
                .map(|j| cheb(xi, &x[j * dx..(j + 1) * dx]).max(cheb(yi, &y[j * dy..(j + 1) * dy])))
                .collect();
            d.sort_by(f64::total_cmp);
            let eps = d[k - 1];
            let nx = (0..n)
                .filter(|&j| j != i && cheb(xi, &x[j * dx..(j + 1) * dx]) < eps)
                .count();
            let ny = (0..n)
                .filter(|&j| j != i && cheb(yi, &y[j * dy..(j + 1) * dy]) < eps)
                .count();
            acc += digamma(nx as f64 + 1.0) + digamma(ny as f64 + 1.0);
        }
        digamma(n as f64) + digamma(k as f64) - acc / n as f64
    }

    fn brute_cd(c: &[f64], labels: &[u32], k: usize) -> f64 {
        let n = c.len();
        let count = |l: u32| labels.iter().filter(|&&m| m == l).count();
        let kept: Vec<usize> = (0..n).filter(|&i| count(labels[i]) > 1).collect();
        let mut acc = 0.0;
        for &i in &kept {
            let nc = count(labels[i]);
            let ki = k.min(nc - 1);
            let mut d: Vec<f64> = (0..n)
                .filter(|&j| j != i && labels[j] == labels[i])
                .map(|j| (c[i] - c[j]).abs())
                .collect();
            d.sort_by(f64::total_cmp);
            let r = d[ki - 1];
            let m = kept.iter().filter(|&&j| (c[i] - c[j]).abs() < r).count();
            acc += digamma(ki as f64) - digamma(nc as f64) - digamma(m as f64);
        }
        digamma(kept.len() as f64) + acc / kept.len() as f64
    }

    fn raw(k: usize) -> KsgMutualInformation {
        KsgMutualInformation::new(KsgParams {
            k,
            clip_negative: false,
        })
        .unwrap()
    }

    #[test]
    fn digamma_convention_e34() {
        // ψ(1) = −γ, ψ(x + 1) = ψ(x) + 1/x (scipy.special.digamma).
        assert!((digamma(1.0) + 0.577_215_664_901_532_9).abs() < 1e-13);
        assert!((digamma(4.0) - (digamma(3.0) + 1.0 / 3.0)).abs() < 1e-13);
        assert!((digamma(100.0) - 4.600_161_852_738_087).abs() < 1e-13);
    }

    #[test]
    fn params_rule() {
        assert!(matches!(
            KsgMutualInformation::new(KsgParams {
                k: 0,
                clip_negative: true
            }),
            Err(SelectionError::Check(CheckError::InvalidParam {
                field: "k",
                ..
            }))
        ));
        assert_eq!(KsgParams::default().k, 3);
    }

    #[test]
    fn matches_brute_force_continuous() {
        let a = lcg(1, 300);
        let b = lcg(2, 300);
        // Dependent 1-D pair and a 2-D x.
        let y: Vec<f64> = a.iter().zip(&b).map(|(p, q)| p + 0.3 * q).collect();
        for k in [1, 3, 7] {
            let got = raw(k).continuous(&a, 1, &y, 1).unwrap();
            let want = brute_cc(&a, 1, &y, 1, k);
            assert!((got - want).abs() < 1e-12, "k={k}: {got} vs {want}");
        }
        let x2: Vec<f64> = a.iter().zip(&b).flat_map(|(p, q)| [*p, *q]).collect();
        let got = raw(3).continuous(&x2, 2, &y, 1).unwrap();
        assert!((got - brute_cc(&x2, 2, &y, 1, 3)).abs() < 1e-12);
        assert!(got > 0.5);
    }

    #[test]
    fn matches_brute_force_discrete() {
        let u = lcg(5, 400);
        let labels: Vec<u32> = (0..400).map(|i| (i % 7 % 4) as u32).collect();
        let c: Vec<f64> = u
            .iter()
            .zip(&labels)
            .map(|(v, &l)| v + 0.4 * l as f64)
            .collect();
        for k in [1, 3, 5] {
            let got = raw(k).continuous_discrete(&c, &labels).unwrap();
            let want = brute_cd(&c, &labels, k);
            assert!((got - want).abs() < 1e-12, "k={k}: {got} vs {want}");
        }
        // A label held by one row is dropped; a label with 2 rows has k_i = 1.
        let mut l2 = labels.clone();
        l2[0] = 9;
        l2[1] = 8;
        l2[2] = 8;
        let got = raw(3).continuous_discrete(&c, &l2).unwrap();
        assert!((got - brute_cd(&c, &l2, 3)).abs() < 1e-12);
        let per = raw(3).per_column(&c, 1, &labels).unwrap();
        assert_eq!(per[0], raw(3).continuous_discrete(&c, &labels).unwrap());
    }

    /// The presorted path equals `per_column` bit for bit: continuous
    /// columns, a column with many ties, a singleton label and a label with
    /// two rows, for several k.
    #[test]
    fn presorted_columns_equal_per_column_bit_for_bit() {
        let n = 500;
        let u = lcg(21, n * 4);
        let labels: Vec<u32> = (0..n).map(|i| ((i / 25) % 5) as u32).collect();
        let mut x = Vec::with_capacity(n * 4);
        for i in 0..n {
            let l = labels[i] as f64;
            x.extend([
                u[i * 4] + 0.3 * l,
                (u[i * 4 + 1] * 6.0).floor() + l,
                u[i * 4 + 2],
                -2.0 * u[i * 4 + 3] + 0.1 * l,
            ]);
        }
        let sorted = SortedColumns::new(&x, 4).unwrap();
        let mut odd = labels.clone();
        odd[3] = 9;
        odd[7] = 8;
        odd[8] = 8;
        for k in [1, 3, 6] {
            for l in [&labels, &odd] {
                let est = raw(k);
                let want = est.per_column(&x, 4, l).unwrap();
                let got = est
                    .per_column_sorted(&x, 4, &sorted, &[0, 1, 2, 3], l)
                    .unwrap();
                let bits = |v: &[f64]| v.iter().map(|m| m.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&got), bits(&want), "k = {k}");
                let some = est.per_column_sorted(&x, 4, &sorted, &[3, 1], l).unwrap();
                assert_eq!(bits(&some), bits(&[want[3], want[1]]));
            }
        }
        assert!(
            raw(3)
                .per_column_sorted(&x, 4, &sorted, &[4], &labels)
                .is_err()
        );
        let other = SortedColumns::new(&x[..8], 4).unwrap();
        assert!(
            raw(3)
                .per_column_sorted(&x, 4, &other, &[0], &labels)
                .is_err()
        );
    }

    /// The galloping search equals the binary search from every hint.
    #[test]
    fn galloping_partition_point_equals_binary_search() {
        let keys: Vec<f64> = [0.0, 0.5, 0.5, 1.0, 1.0, 1.0, 2.0, 3.5, 3.5, 9.0]
            .into_iter()
            .collect();
        for cut in [-1.0, 0.0, 0.5, 0.7, 1.0, 2.0, 3.5, 8.0, 9.0, 10.0] {
            let pred = |v: f64| v <= cut;
            let want = keys.partition_point(|&v| pred(v));
            for hint in 0..=keys.len() + 2 {
                assert_eq!(
                    partition_point_near(&keys, hint, pred),
                    want,
                    "{cut} {hint}"
                );
            }
        }
        assert_eq!(partition_point_near(&[], 0, |_| true), 0);
    }

    #[test]
    fn independent_is_about_zero_and_clipped() {
        let a = lcg(11, 500);
        let b = lcg(12, 500);
        let est = KsgMutualInformation::new(KsgParams::default()).unwrap();
        let mi = est.continuous(&a, 1, &b, 1).unwrap();
        assert!((0.0..0.05).contains(&mi), "{mi}");
        let labels: Vec<u32> = (0..500).map(|i| (i % 3) as u32).collect();
        let mi = est.continuous_discrete(&a, &labels).unwrap();
        assert!((0.0..0.05).contains(&mi));
    }

    #[test]
    fn ties_do_not_panic() {
        let c = vec![1.0; 20];
        let labels: Vec<u32> = (0..20).map(|i| (i % 2) as u32).collect();
        let est = KsgMutualInformation::new(KsgParams::default()).unwrap();
        let mi = est.continuous_discrete(&c, &labels).unwrap();
        assert!(mi.is_finite());
        let mi = est.continuous(&c, 1, &c, 1).unwrap();
        assert!(mi.is_finite());
    }

    #[test]
    fn data_errors() {
        let est = KsgMutualInformation::new(KsgParams::default()).unwrap();
        assert!(matches!(
            est.continuous(&[1.0, 2.0, 3.0], 1, &[1.0, 2.0, 3.0], 1),
            Err(SelectionError::Check(CheckError::TooFewRows {
                got: 3,
                needed: 4,
                ..
            }))
        ));
        assert!(est.continuous(&[1.0; 5], 1, &[1.0; 4], 1).is_err());
        assert!(est.continuous_discrete(&[1.0, f64::NAN], &[0, 0]).is_err());
        assert!(est.continuous_discrete(&[1.0, 2.0], &[0, 1]).is_err());
        assert!(est.continuous_discrete(&[1.0, 2.0], &[0]).is_err());
        assert!(est.continuous_discrete(&[], &[]).is_err());
    }
}
