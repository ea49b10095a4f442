//! Wu–Lin–Weng pairwise coupling, method 2 (JMLR 2004; ALGORITHMS.md §2.1, E7):
//! given r_ij ≈ P(y = i | y ∈ {i, j}, x) with r_ji = 1 − r_ij, find p minimising
//! Σ_i Σ_{j≠i} (r_ji p_i − r_ij p_j)² subject to Σ p = 1, i.e. Qp = λe with
//! Q_tt = Σ_{j≠t} r_jt² and Q_tj = −r_jt r_tj (the constraints p ≥ 0 are
//! inactive at the optimum).
//!
//! [`Coupling::Exact`] solves the (k+1)×(k+1) KKT system by Gaussian
//! elimination with partial pivoting; [`Coupling::LibsvmIteration`] replays
//! LIBSVM's `multiclass_probability` fixed point. Neither allocates: both work
//! in a caller scratch of [`coupling_scratch_len`] values.

use terrain_dsp::log_space;

use super::params::Coupling;
use terrain_math::CheckError;

use crate::error::{ClassifierError, check_len};

/// Scratch values [`couple`] needs for `k` classes.
pub fn coupling_scratch_len(k: usize) -> usize {
    (k + 1) * (k + 1) + (k + 1)
}

/// Couples the `k × k` row-major matrix `r` (`r[i·k + j]` = r_ij; the diagonal is
/// ignored) into posteriors `p` (length k, non-negative, summing to 1).
///
/// Errors: wrong lengths, k < 2, or a non-finite r_ij.
pub fn couple(
    method: Coupling,
    r: &[f64],
    k: usize,
    scratch: &mut [f64],
    p: &mut [f64],
) -> Result<(), ClassifierError> {
    if k < 2 {
        return Err(CheckError::Length {
            what: "coupled classes",
            got: k,
            expected: 2,
        }
        .into());
    }
    check_len("pairwise probabilities", r.len(), k * k)?;
    check_len("coupled posterior", p.len(), k)?;
    if scratch.len() < coupling_scratch_len(k) {
        return Err(CheckError::Length {
            what: "coupling scratch",
            got: scratch.len(),
            expected: coupling_scratch_len(k),
        }
        .into());
    }
    if let Some((i, v)) = r
        .iter()
        .enumerate()
        .find(|&(i, v)| i / k != i % k && !v.is_finite())
    {
        return Err(CheckError::NonFinite {
            what: "pairwise probabilities",
            index: i,
            width: 1,
            value: *v,
        }
        .into());
    }
    let solved = match method {
        Coupling::Exact => exact(r, k, scratch, p),
        Coupling::LibsvmIteration => false,
    };
    if !solved {
        libsvm_iteration(r, k, scratch, p);
    }
    // Rounding can leave −1e-17 where the optimum is 0.
    for v in p.iter_mut() {
        *v = v.max(0.0);
    }
    log_space::normalize(p);
    Ok(())
}

/// Q_tj of method 2.
#[inline]
fn q_entry(r: &[f64], k: usize, t: usize, j: usize) -> f64 {
    if t == j {
        (0..k)
            .filter(|&i| i != t)
            .map(|i| r[i * k + t] * r[i * k + t])
            .sum()
    } else {
        -r[j * k + t] * r[t * k + j]
    }
}

/// Solves `[Q e; eᵀ 0]·[p; b] = [0; 1]`. Returns false (leaving `p` unspecified)
/// if the system is numerically singular, which only happens when some r_ij is
/// 0 or 1 for a whole class.
fn exact(r: &[f64], k: usize, scratch: &mut [f64], p: &mut [f64]) -> bool {
    let n = k + 1;
    let (a, rest) = scratch.split_at_mut(n * n);
    let z = &mut rest[..n];
    for t in 0..k {
        for j in 0..k {
            a[t * n + j] = q_entry(r, k, t, j);
        }
        a[t * n + k] = 1.0;
        a[k * n + t] = 1.0;
        z[t] = 0.0;
    }
    a[k * n + k] = 0.0;
    z[k] = 1.0;
    let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for col in 0..n {
        let mut piv = col;
        for row in col + 1..n {
            if a[row * n + col].abs() > a[piv * n + col].abs() {
                piv = row;
            }
        }
        let pv = a[piv * n + col];
        if pv.is_nan() || pv.abs() <= scale * 1e-14 {
            return false;
        }
        if piv != col {
            for j in 0..n {
                a.swap(piv * n + j, col * n + j);
            }
            z.swap(piv, col);
        }
        for row in col + 1..n {
            let f = a[row * n + col] / pv;
            if f != 0.0 {
                for j in col..n {
                    a[row * n + j] -= f * a[col * n + j];
                }
                z[row] -= f * z[col];
            }
        }
    }
    for col in (0..n).rev() {
        let s: f64 = (col + 1..n).map(|j| a[col * n + j] * z[j]).sum();
        z[col] = (z[col] - s) / a[col * n + col];
    }
    p.copy_from_slice(&z[..k]);
    p.iter().all(|v| v.is_finite())
}

/// LIBSVM's fixed point: p = 1/k; sweep t = 0..k with
/// p_t += ((pᵀQp) − (Qp)_t)/Q_tt and renormalisation, keeping Qp and pᵀQp
/// updated; stop when max_t |(Qp)_t − pᵀQp| < 0.005/k, at most max(100, k) sweeps.
fn libsvm_iteration(r: &[f64], k: usize, scratch: &mut [f64], p: &mut [f64]) {
    let (q, rest) = scratch.split_at_mut(k * k);
    let qp = &mut rest[..k];
    for t in 0..k {
        for j in 0..k {
            q[t * k + j] = q_entry(r, k, t, j);
        }
    }
    p.iter_mut().for_each(|v| *v = 1.0 / k as f64);
    let eps = 0.005 / k as f64;
    for _ in 0..100.max(k) {
        let mut pqp = 0.0;
        for t in 0..k {
            qp[t] = (0..k).map(|j| q[t * k + j] * p[j]).sum();
            pqp += p[t] * qp[t];
        }
        let max_error = qp.iter().fold(0.0f64, |m, v| m.max((v - pqp).abs()));
        if max_error < eps {
            break;
        }
        for t in 0..k {
            let qtt = q[t * k + t];
            if qtt.is_nan() || qtt <= 0.0 {
                continue;
            }
            let diff = (pqp - qp[t]) / qtt;
            p[t] += diff;
            let scale = 1.0 + diff;
            pqp = (pqp + diff * (diff * qtt + 2.0 * qp[t])) / scale / scale;
            for j in 0..k {
                qp[j] = (qp[j] + diff * q[t * k + j]) / scale;
                p[j] /= scale;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// r_ij = p_i/(p_i + p_j) for a true p: method 2 recovers p exactly.
    fn consistent(p: &[f64]) -> Vec<f64> {
        let k = p.len();
        let mut r = vec![0.0; k * k];
        for i in 0..k {
            for j in 0..k {
                if i != j {
                    r[i * k + j] = p[i] / (p[i] + p[j]);
                }
            }
        }
        r
    }

    #[test]
    fn consistent_pairwise_probabilities_give_back_the_posterior() {
        let truth = [0.5, 0.2, 0.15, 0.1, 0.05];
        let r = consistent(&truth);
        let mut scratch = vec![0.0; coupling_scratch_len(5)];
        let mut p = [0.0; 5];
        couple(Coupling::Exact, &r, 5, &mut scratch, &mut p).unwrap();
        for (a, b) in p.iter().zip(&truth) {
            assert!((a - b).abs() < 1e-14);
        }
        // The iteration stops on its residual, max_t |(Qp)_t − pᵀQp| < 0.005/k,
        // not on the distance to the optimum (here 1.6e-3).
        couple(Coupling::LibsvmIteration, &r, 5, &mut scratch, &mut p).unwrap();
        let qp: Vec<f64> = (0..5)
            .map(|t| (0..5).map(|j| q_entry(&r, 5, t, j) * p[j]).sum())
            .collect();
        let pqp: f64 = p.iter().zip(&qp).map(|(a, b)| a * b).sum();
        assert!(qp.iter().all(|v| (v - pqp).abs() < 0.005 / 5.0));
        assert!(p.iter().zip(&truth).all(|(a, b)| (a - b).abs() < 2e-3));
    }

    #[test]
    fn exact_solution_satisfies_the_optimality_system() {
        let k = 4;
        let mut r = vec![0.0; k * k];
        let vals = [0.9, 0.3, 0.65, 0.2, 0.55, 0.8];
        let mut v = vals.iter();
        for i in 0..k {
            for j in i + 1..k {
                let x = *v.next().unwrap();
                r[i * k + j] = x;
                r[j * k + i] = 1.0 - x;
            }
        }
        let mut scratch = vec![0.0; coupling_scratch_len(k)];
        let mut p = vec![0.0; k];
        couple(Coupling::Exact, &r, k, &mut scratch, &mut p).unwrap();
        let qp: Vec<f64> = (0..k)
            .map(|t| (0..k).map(|j| q_entry(&r, k, t, j) * p[j]).sum())
            .collect();
        for t in 1..k {
            assert!((qp[t] - qp[0]).abs() < 1e-14, "{qp:?}");
        }
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(p.iter().all(|&x| x > 0.0));
    }

    #[test]
    fn bad_inputs_are_rejected() {
        let mut scratch = vec![0.0; coupling_scratch_len(3)];
        let mut p = [0.0; 3];
        let mut r = consistent(&[0.2, 0.3, 0.5]);
        assert!(couple(Coupling::Exact, &r[..8], 3, &mut scratch, &mut p).is_err());
        assert!(couple(Coupling::Exact, &r, 3, &mut scratch[..3], &mut p).is_err());
        assert!(couple(Coupling::Exact, &r, 3, &mut scratch, &mut p[..2]).is_err());
        assert!(couple(Coupling::Exact, &r[..1], 1, &mut scratch, &mut p[..1]).is_err());
        r[1] = f64::NAN;
        assert!(matches!(
            couple(Coupling::Exact, &r, 3, &mut scratch, &mut p),
            Err(ClassifierError::Check(CheckError::NonFinite {
                index: 1,
                ..
            }))
        ));
    }
}
