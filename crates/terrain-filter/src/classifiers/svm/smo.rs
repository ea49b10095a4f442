//! SMO for the C-SVC dual of one binary problem:
//!
//! min_α ½αᵀQα − eᵀα  s.t.  yᵀα = 0, 0 ≤ α_t ≤ C,  Q_ts = y_t y_s K(x_t, x_s),
//!
//! as LIBSVM's `Solver` does it: the second-order working-set selection of Fan,
//! Chen and Lin (2005, "WSS3": i maximises −y_i ∇_i over I_up, j minimises the
//! second-order decrease over I_low), the same two-variable update with its
//! clipping, the gradient `G` kept on the active set and `Ḡ = Σ_{α_s = C} C·Q_s`
//! on all variables, shrinking every min(l, 1000) iterations with one unshrink
//! when the violation first falls below 10·tol, and ρ from the free variables
//! (or the midpoint of the bounds). Differences: kernel rows are f64 (LIBSVM:
//! f32), and the active set is a list of variable indices rather than a
//! physically permuted problem, so ties in the selection may break differently;
//! the optimum is the same.
//!
//! The variables are a subset of the rows of a [`KernelCache`] (`rows[t]` is the
//! cache row of variable t), so that the internal-CV machines of a pair reuse the
//! kernel rows of the final one.

use super::kernel::KernelCache;

/// LIBSVM's τ: the curvature used when K_ii + K_jj − 2K_ij ≤ 0 (duplicate points).
const TAU: f64 = 1e-12;

/// Stopping rule and box of one solve.
#[derive(Debug, Clone, Copy)]
pub(crate) struct SmoSettings {
    /// Box constraint C.
    pub c: f64,
    /// Stop when m(α) − M(α) < tol.
    pub tol: f64,
    /// LIBSVM shrinking.
    pub shrinking: bool,
    /// Iteration limit.
    pub max_iter: usize,
}

/// The solution of one binary problem.
#[derive(Debug, Clone)]
pub(crate) struct SmoSolution {
    /// α_t ∈ [0, C] per variable.
    pub alpha: Vec<f64>,
    /// The offset: f(x) = Σ_t y_t α_t K(x_t, x) − ρ.
    pub rho: f64,
    /// SMO iterations.
    pub iterations: usize,
    /// Whether the tolerance was reached before the iteration limit.
    pub converged: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bound {
    Lower,
    Free,
    Upper,
}

struct Solver<'s, 'c> {
    cache: &'s mut KernelCache<'c>,
    rows: &'s [u32],
    y: &'s [f64],
    c: f64,
    tol: f64,
    alpha: Vec<f64>,
    g: Vec<f64>,
    g_bar: Vec<f64>,
    status: Vec<Bound>,
    active: Vec<u32>,
    unshrink: bool,
}

/// Solves the C-SVC dual over the cache rows `rows` with labels `y` (±1).
///
/// # Panics
/// If `rows` and `y` differ in length or a row is out of the cache (caller bugs).
pub(crate) fn solve(
    cache: &mut KernelCache<'_>,
    rows: &[u32],
    y: &[f64],
    settings: SmoSettings,
) -> SmoSolution {
    assert_eq!(rows.len(), y.len(), "one label per variable");
    let m = rows.len();
    let mut s = Solver {
        cache,
        rows,
        y,
        c: settings.c,
        tol: settings.tol,
        alpha: vec![0.0; m],
        // ∇ = Qα − e at α = 0.
        g: vec![-1.0; m],
        g_bar: vec![0.0; m],
        status: vec![Bound::Lower; m],
        active: (0..m as u32).collect(),
        unshrink: false,
    };
    let period = m.clamp(1, 1000);
    let mut counter = period + 1;
    let mut iterations = 0;
    let mut converged = false;
    while iterations < settings.max_iter {
        counter -= 1;
        if counter == 0 {
            counter = period;
            if settings.shrinking {
                s.shrink();
            }
        }
        let (i, j) = match s.select_working_set() {
            Some(ij) => ij,
            None => {
                // Optimal on the active set: check every variable.
                s.reconstruct_gradient();
                s.activate_all();
                match s.select_working_set() {
                    Some(ij) => {
                        counter = 1;
                        ij
                    }
                    None => {
                        converged = true;
                        break;
                    }
                }
            }
        };
        iterations += 1;
        s.step(i, j);
    }
    if !converged {
        s.reconstruct_gradient();
        s.activate_all();
    }
    let rho = s.rho();
    SmoSolution {
        alpha: s.alpha,
        rho,
        iterations,
        converged,
    }
}

impl Solver<'_, '_> {
    fn activate_all(&mut self) {
        self.active.clear();
        self.active.extend(0..self.alpha.len() as u32);
    }

    /// WSS3; `None` when the maximal violation is below `tol` (optimal on the
    /// active set).
    fn select_working_set(&mut self) -> Option<(usize, usize)> {
        let Solver {
            cache,
            rows,
            y,
            g,
            status,
            active,
            tol,
            ..
        } = self;
        let mut g_max = f64::NEG_INFINITY;
        let mut i = None;
        for &t in active.iter() {
            let t = t as usize;
            if y[t] > 0.0 {
                if status[t] != Bound::Upper && -g[t] >= g_max {
                    g_max = -g[t];
                    i = Some(t);
                }
            } else if status[t] != Bound::Lower && g[t] >= g_max {
                g_max = g[t];
                i = Some(t);
            }
        }
        let i = i?;
        let k_i = cache.row(rows[i] as usize);
        let mut g_max2 = f64::NEG_INFINITY;
        let mut j = None;
        let mut obj_min = f64::INFINITY;
        for &t in active.iter() {
            let t = t as usize;
            let grad_diff = if y[t] > 0.0 {
                if status[t] == Bound::Lower {
                    continue;
                }
                g_max2 = g_max2.max(g[t]);
                g_max + g[t]
            } else {
                if status[t] == Bound::Upper {
                    continue;
                }
                g_max2 = g_max2.max(-g[t]);
                g_max - g[t]
            };
            if grad_diff > 0.0 {
                // Q_ii + Q_tt − 2 y_i y_t Q_it = K_ii + K_tt − 2 K_it, K_ii = 1 (RBF).
                let quad = 2.0 - 2.0 * k_i[rows[t] as usize];
                let obj = -(grad_diff * grad_diff) / if quad > 0.0 { quad } else { TAU };
                if obj <= obj_min {
                    obj_min = obj;
                    j = Some(t);
                }
            }
        }
        if g_max + g_max2 < *tol {
            return None;
        }
        Some((i, j?))
    }

    /// The analytic two-variable update and the gradient updates.
    fn step(&mut self, i: usize, j: usize) {
        let Solver {
            cache,
            rows,
            y,
            c,
            alpha,
            g,
            g_bar,
            status,
            active,
            ..
        } = self;
        let c = *c;
        let (k_i, k_j) = cache.two_rows(rows[i] as usize, rows[j] as usize);
        let k_ij = k_i[rows[j] as usize];
        let (old_i, old_j) = (alpha[i], alpha[j]);
        let quad = {
            let q = 2.0 - 2.0 * k_ij;
            if q > 0.0 { q } else { TAU }
        };
        let (mut a_i, mut a_j) = (old_i, old_j);
        if y[i] != y[j] {
            let delta = (-g[i] - g[j]) / quad;
            let diff = a_i - a_j;
            a_i += delta;
            a_j += delta;
            if diff > 0.0 {
                if a_j < 0.0 {
                    a_j = 0.0;
                    a_i = diff;
                }
            } else if a_i < 0.0 {
                a_i = 0.0;
                a_j = -diff;
            }
            // C_i = C_j, so LIBSVM's `diff > C_i − C_j` is `diff > 0`.
            if diff > 0.0 {
                if a_i > c {
                    a_i = c;
                    a_j = c - diff;
                }
            } else if a_j > c {
                a_j = c;
                a_i = c + diff;
            }
        } else {
            let delta = (g[i] - g[j]) / quad;
            let sum = a_i + a_j;
            a_i -= delta;
            a_j += delta;
            clip_keeping_sum(sum, c, &mut a_i, &mut a_j);
            clip_keeping_sum(sum, c, &mut a_j, &mut a_i);
        }
        alpha[i] = a_i;
        alpha[j] = a_j;
        // ∇_k += Q_ki Δα_i + Q_kj Δα_j = y_k (y_i K_ki Δα_i + y_j K_kj Δα_j).
        let (ci, cj) = (y[i] * (a_i - old_i), y[j] * (a_j - old_j));
        for &k in active.iter() {
            let k = k as usize;
            let r = rows[k] as usize;
            g[k] += y[k] * (k_i[r] * ci + k_j[r] * cj);
        }
        for (t, k_t) in [(i, k_i), (j, k_j)] {
            let was_upper = status[t] == Bound::Upper;
            status[t] = if alpha[t] >= c {
                Bound::Upper
            } else if alpha[t] <= 0.0 {
                Bound::Lower
            } else {
                Bound::Free
            };
            let is_upper = status[t] == Bound::Upper;
            if was_upper != is_upper {
                // Ḡ_k ± C·Q_kt over every variable.
                let w = if is_upper { c * y[t] } else { -c * y[t] };
                for (k, gb) in g_bar.iter_mut().enumerate() {
                    *gb += w * y[k] * k_t[rows[k] as usize];
                }
            }
        }
    }

    /// LIBSVM's shrinking: drop bounded variables that cannot enter a violating
    /// pair; the first time the violation is below 10·tol, restore the full
    /// gradient and the full set before shrinking again.
    fn shrink(&mut self) {
        let (mut g_max1, mut g_max2) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        for &t in &self.active {
            let t = t as usize;
            let (g, st) = (self.g[t], self.status[t]);
            if self.y[t] > 0.0 {
                if st != Bound::Upper {
                    g_max1 = g_max1.max(-g);
                }
                if st != Bound::Lower {
                    g_max2 = g_max2.max(g);
                }
            } else {
                if st != Bound::Upper {
                    g_max2 = g_max2.max(-g);
                }
                if st != Bound::Lower {
                    g_max1 = g_max1.max(g);
                }
            }
        }
        if !self.unshrink && g_max1 + g_max2 <= self.tol * 10.0 {
            self.unshrink = true;
            self.reconstruct_gradient();
            self.activate_all();
        }
        let (y, g, status) = (&self.y, &self.g, &self.status);
        self.active.retain(|&t| {
            let t = t as usize;
            let shrunk = match status[t] {
                Bound::Upper if y[t] > 0.0 => -g[t] > g_max1,
                Bound::Upper => -g[t] > g_max2,
                Bound::Lower if y[t] > 0.0 => g[t] > g_max2,
                Bound::Lower => g[t] > g_max1,
                Bound::Free => false,
            };
            !shrunk
        });
    }

    /// Recomputes ∇ of the inactive variables from Ḡ and the free variables
    /// (free variables are never shrunk, so they are all active).
    fn reconstruct_gradient(&mut self) {
        let m = self.alpha.len();
        if self.active.len() == m {
            return;
        }
        let mut is_active = vec![false; m];
        for &t in &self.active {
            is_active[t as usize] = true;
        }
        let inactive: Vec<usize> = (0..m).filter(|&t| !is_active[t]).collect();
        let free: Vec<usize> = self
            .active
            .iter()
            .map(|&t| t as usize)
            .filter(|&t| self.status[t] == Bound::Free)
            .collect();
        for &t in &inactive {
            self.g[t] = self.g_bar[t] - 1.0;
        }
        let Solver {
            cache,
            rows,
            y,
            alpha,
            g,
            ..
        } = self;
        // LIBSVM's choice of loop order: fetch the fewer kernel rows.
        if free.len() * m > 2 * (m - inactive.len()) * inactive.len() {
            for &t in &inactive {
                let k_t = cache.row(rows[t] as usize);
                let s: f64 = free
                    .iter()
                    .map(|&f| alpha[f] * y[f] * k_t[rows[f] as usize])
                    .sum();
                g[t] += y[t] * s;
            }
        } else {
            for &f in &free {
                let k_f = cache.row(rows[f] as usize);
                let w = alpha[f] * y[f];
                for &t in &inactive {
                    g[t] += w * y[t] * k_f[rows[t] as usize];
                }
            }
        }
    }

    /// ρ: the mean of y_t ∇_t over free variables, or the midpoint of the
    /// feasible interval when none is free.
    fn rho(&self) -> f64 {
        let (mut ub, mut lb) = (f64::INFINITY, f64::NEG_INFINITY);
        let (mut n_free, mut sum_free) = (0usize, 0.0);
        for &t in &self.active {
            let t = t as usize;
            let yg = self.y[t] * self.g[t];
            match (self.status[t], self.y[t] > 0.0) {
                (Bound::Upper, false) | (Bound::Lower, true) => ub = ub.min(yg),
                (Bound::Upper, true) | (Bound::Lower, false) => lb = lb.max(yg),
                (Bound::Free, _) => {
                    n_free += 1;
                    sum_free += yg;
                }
            }
        }
        if n_free > 0 {
            sum_free / n_free as f64
        } else {
            (ub + lb) / 2.0
        }
    }
}

/// One of LIBSVM's two box clips after a same-label update (`Solver::Solve` in
/// `svm.cpp`), which keep α_i + α_j = `sum`: above the box (`sum > C`) an `a`
/// past C is set to C; below it a negative `b` is set to 0. The update applies
/// it to (α_i, α_j), then to (α_j, α_i).
#[inline]
fn clip_keeping_sum(sum: f64, c: f64, a: &mut f64, b: &mut f64) {
    if sum > c {
        if *a > c {
            *a = c;
            *b = sum - c;
        }
    } else if *b < 0.0 {
        *b = 0.0;
        *a = sum;
    }
}

#[cfg(test)]
mod tests {
    use super::super::kernel::rbf;
    use super::*;

    fn settings(c: f64, shrinking: bool) -> SmoSettings {
        SmoSettings {
            c,
            tol: 1e-10,
            shrinking,
            max_iter: 1_000_000,
        }
    }

    /// Two overlapping 2-D classes from a fixed pseudo-random sequence.
    fn toy(n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut x = Vec::new();
        let mut y = Vec::new();
        for t in 0..n {
            let label = if t % 2 == 0 { 1.0 } else { -1.0 };
            x.push(label * 0.6 + 2.0 * next() - 1.0);
            x.push(2.0 * next() - 1.0);
            y.push(label);
        }
        (x, y)
    }

    #[test]
    fn two_points_have_the_analytic_solution() {
        let x = [0.0, 0.0, 1.0, 0.5];
        let gamma = 0.8;
        let k = rbf(gamma, &x[..2], &x[2..]);
        for c in [0.3, 100.0] {
            let mut cache = KernelCache::new(&x, 2, gamma, 1e6);
            let sol = solve(&mut cache, &[0, 1], &[1.0, -1.0], settings(c, true));
            let want = (1.0 / (1.0 - k)).min(c);
            assert!((sol.alpha[0] - want).abs() < 1e-9, "{c}: {:?}", sol.alpha);
            assert!((sol.alpha[1] - want).abs() < 1e-9);
            assert!(sol.rho.abs() < 1e-9);
            assert!(sol.converged);
        }
    }

    #[test]
    fn solution_satisfies_the_kkt_conditions_with_and_without_shrinking() {
        let (x, y) = toy(120);
        let gamma = 1.5;
        let rows: Vec<u32> = (0..y.len() as u32).collect();
        let c = 2.0;
        let mut sols = Vec::new();
        for shrinking in [true, false] {
            let mut cache = KernelCache::new(&x, 2, gamma, 1e8);
            let sol = solve(&mut cache, &rows, &y, settings(c, shrinking));
            assert!(sol.converged);
            let f = |p: &[f64]| -> f64 {
                (0..y.len())
                    .map(|t| y[t] * sol.alpha[t] * rbf(gamma, &x[2 * t..2 * t + 2], p))
                    .sum::<f64>()
                    - sol.rho
            };
            let balance: f64 = sol.alpha.iter().zip(&y).map(|(a, y)| a * y).sum();
            assert!(balance.abs() < 1e-9);
            let mut n_free = 0;
            for t in 0..y.len() {
                let a = sol.alpha[t];
                assert!((0.0..=c).contains(&a));
                let margin = y[t] * f(&x[2 * t..2 * t + 2]);
                if a <= 0.0 {
                    assert!(margin >= 1.0 - 1e-8, "{t}: α = 0, margin {margin}");
                } else if a >= c {
                    assert!(margin <= 1.0 + 1e-8, "{t}: α = C, margin {margin}");
                } else {
                    n_free += 1;
                    assert!((margin - 1.0).abs() < 1e-8, "{t}: free, margin {margin}");
                }
            }
            assert!(n_free > 0);
            sols.push(sol);
        }
        for t in 0..y.len() {
            assert!((sols[0].alpha[t] - sols[1].alpha[t]).abs() < 1e-7);
        }
        assert!((sols[0].rho - sols[1].rho).abs() < 1e-8);
    }

    #[test]
    fn a_subset_of_cache_rows_is_its_own_problem() {
        let (x, y) = toy(60);
        let gamma = 1.0;
        let subset: Vec<u32> = (0..60u32).filter(|t| t % 3 != 0).collect();
        let y_sub: Vec<f64> = subset.iter().map(|&t| y[t as usize]).collect();
        let mut shared = KernelCache::new(&x, 2, gamma, 1e8);
        let a = solve(&mut shared, &subset, &y_sub, settings(1.0, true));
        let x_sub: Vec<f64> = subset
            .iter()
            .flat_map(|&t| x[2 * t as usize..2 * t as usize + 2].to_vec())
            .collect();
        let mut own = KernelCache::new(&x_sub, 2, gamma, 1e8);
        let rows: Vec<u32> = (0..subset.len() as u32).collect();
        let b = solve(&mut own, &rows, &y_sub, settings(1.0, true));
        for t in 0..subset.len() {
            assert!((a.alpha[t] - b.alpha[t]).abs() < 1e-7);
        }
        assert!((a.rho - b.rho).abs() < 1e-8);
    }

    #[test]
    fn iteration_limit_is_reported_not_fatal() {
        let (x, y) = toy(80);
        let rows: Vec<u32> = (0..80).collect();
        let mut cache = KernelCache::new(&x, 2, 1.0, 1e8);
        let sol = solve(
            &mut cache,
            &rows,
            &y,
            SmoSettings {
                max_iter: 3,
                ..settings(1.0, true)
            },
        );
        assert!(!sol.converged);
        assert_eq!(sol.iterations, 3);
        assert!(sol.rho.is_finite());
    }
}
