//! The MRF objective (6.4) term by term (ALGORITHMS.md §5.2), the slow oracle
//! for the closed form the iteration uses.
//!
//! ```text
//! L2 = Σ_i [ ln Σ_j N(x_i; μ_j, Σ_j)·π_ij
//!            − β·( Σ_j s_ij ln(s_ij/π_ij) + Σ_j s_ij ln(s_ij/π_{N_i j}) − Σ_j s_ij ln s_ij )
//!            − ½·( Σ_j q_ij ln(q_ij/p_ij) + Σ_j q_ij ln(q_ij/p_{N_i j}) − Σ_j q_ij ln q_ij ) ]
//! ```
//! with 0·ln 0 = 0 and probabilities floored at 1e-300 inside logs (§0).
//!
//! **Closed form.** When s_i ∝ π_i ⊙ π_{N_i} and q_i ∝ p_i ⊙ p_{N_i} (steps 2–3
//! of §5.3, which is the state at which step 4 evaluates L2), each bracket
//! collapses: ln s_ij − ln π_ij − ln π_{N_i j} = −ln Z^s_i with
//! Z^s_i = Σ_j π_ij π_{N_i j}, so the β-term is +β ln Z^s_i and the q-term
//! +½ ln Z^q_i. The iteration therefore evaluates
//! L2 = Σ_i [ln Σ_j N π_ij + β ln Z^s_i + ½ ln Z^q_i] from normalisers it has
//! anyway; [`explicit_objective`] checks it.

use terrain_dsp::{Gaussian, log_space};

use super::kernel::NeighbourMixer;
use crate::mixture::log_densities;
use crate::posteriors::Posteriors;

/// `v·ln v`, 0 at 0.
fn xlogx(v: f64) -> f64 {
    if v > 0.0 { v * v.ln() } else { 0.0 }
}

/// `a·ln b` with b floored, 0 when a = 0.
fn xlogy(a: f64, b: f64) -> f64 {
    if a > 0.0 {
        a * b.max(log_space::PROB_FLOOR).ln()
    } else {
        0.0
    }
}

/// The state (6.4) is evaluated at.
pub(crate) struct ObjectiveState<'a> {
    pub components: &'a [Gaussian],
    pub priors: &'a Posteriors,
    pub s: &'a Posteriors,
    pub q: &'a Posteriors,
    pub beta: f64,
}

/// p recomputed from θ and π, sequentially: p_ij ∝ N(x_i | θ_j)·π_ij (π
/// floored at 1e-300), with the log normalisers ln Σ_j N(x_i | θ_j)·π_ij.
fn state_posteriors(x: &[f64], d: usize, st: &ObjectiveState<'_>) -> (Vec<f64>, Vec<f64>) {
    let n = x.len() / d;
    let k = st.components.len();
    let mut log_n = vec![0.0; n * k];
    log_densities(st.components, x, d, &mut log_n);
    let pi = st.priors.as_slice();
    let mut p = vec![0.0; n * k];
    let mut lse = vec![0.0; n];
    for i in 0..n {
        let a: Vec<f64> = (0..k)
            .map(|j| log_n[i * k + j] + pi[i * k + j].max(log_space::PROB_FLOOR).ln())
            .collect();
        lse[i] = log_space::log_sum_exp(&a);
        for j in 0..k {
            p[i * k + j] = (a[j] - lse[i]).exp();
        }
    }
    (p, lse)
}

/// (6.4) evaluated term by term, sequentially; p is recomputed from θ and π.
pub(crate) fn explicit_objective(
    x: &[f64],
    d: usize,
    mixer: &NeighbourMixer,
    st: &ObjectiveState<'_>,
) -> f64 {
    let n = x.len() / d;
    let k = st.components.len();
    let pi = st.priors.as_slice();
    let (p, lse) = state_posteriors(x, d, st);
    let mut pi_n = vec![0.0; n * k];
    let mut p_n = vec![0.0; n * k];
    mixer.mix(pi, k, &mut pi_n);
    mixer.mix(&p, k, &mut p_n);
    let (s, q) = (st.s.as_slice(), st.q.as_slice());
    let mut total = 0.0;
    for (i, lse_i) in lse.iter().enumerate() {
        let mut bs = 0.0;
        let mut bq = 0.0;
        for j in 0..k {
            let ij = i * k + j;
            bs += xlogx(s[ij]) - xlogy(s[ij], pi[ij]) + xlogx(s[ij])
                - xlogy(s[ij], pi_n[ij])
                - xlogx(s[ij]);
            bq += xlogx(q[ij]) - xlogy(q[ij], p[ij]) + xlogx(q[ij])
                - xlogy(q[ij], p_n[ij])
                - xlogx(q[ij]);
        }
        total += lse_i - st.beta * bs - 0.5 * bq;
    }
    total
}

/// The Jensen gap G ≥ 0 of a state: what the M-step's bound gives away,
///
/// ```text
/// G = ½ Σ_ij q_ij [ln p_{N_i j} − Σ_l λ_il ln p_lj − δ_i ln(1/k)]
///   + β Σ_ij s_ij [ln π_{N_i j} − Σ_l λ_il ln π_lj − δ_i ln(1/k)]
///   + ½ Σ_i δ_i KL(q_i ‖ p_i)
/// ```
///
/// (logs floored at 1e-300; δ_i the weight of the uniform distribution in row
/// i's mixture, see the module docs; the last term is the plain-EM bound on
/// the part of ln Z_i no neighbour accounts for, 0 for a row without
/// neighbours, where q_i = p_i). L2 after the next M- and E-step is at least
/// L2 − G: the M-step maximises the bound L2 − G over θ and π (exactly for a
/// symmetric kernel, which the ends of a sequence only approximate).
pub(crate) fn jensen_gap(
    x: &[f64],
    d: usize,
    mixer: &NeighbourMixer,
    st: &ObjectiveState<'_>,
) -> f64 {
    let n = x.len() / d;
    let k = st.components.len();
    let pi = st.priors.as_slice();
    let (p, _) = state_posteriors(x, d, st);
    let ln = |z: &[f64]| -> Vec<f64> {
        z.iter()
            .map(|v| v.max(log_space::PROB_FLOOR).ln())
            .collect()
    };
    let gap = |z: &[f64], weights: &[f64]| -> f64 {
        let mut mixed = vec![0.0; n * k];
        mixer.mix(z, k, &mut mixed);
        let logs = ln(z);
        let mut total = 0.0;
        for i in 0..n {
            let taps = mixer.weights_at(i);
            for j in 0..k {
                // Neighbours, plus the uniform distribution with the weight
                // they leave (all of it for a row without neighbours).
                let tap_sum: f64 = taps.iter().map(|p| p.1).sum();
                let jensen: f64 = taps.iter().map(|&(l, w)| w * logs[l * k + j]).sum::<f64>()
                    + (1.0 - tap_sum).max(0.0) * (1.0 / k as f64).ln();
                let ij = i * k + j;
                if weights[ij] > 0.0 {
                    total += weights[ij] * (mixed[ij].max(log_space::PROB_FLOOR).ln() - jensen);
                }
            }
        }
        total
    };
    let q = st.q.as_slice();
    let mut em_gap = 0.0;
    for i in 0..n {
        let delta = 1.0 - mixer.weights_at(i).iter().map(|p| p.1).sum::<f64>();
        if delta > 1e-15 {
            for j in 0..k {
                let ij = i * k + j;
                if q[ij] > 0.0 {
                    em_gap += delta
                        * q[ij]
                        * (q[ij].max(log_space::PROB_FLOOR).ln()
                            - p[ij].max(log_space::PROB_FLOOR).ln());
                }
            }
        }
    }
    0.5 * gap(&p, q) + st.beta * gap(pi, st.s.as_slice()) + 0.5 * em_gap
}
