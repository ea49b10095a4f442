//! MRF-EM: temporally coherent clustering (ALGORITHMS.md §5, dissertation
//! Ch. 6 and Algorithm 2, after Diplaros, Vlassis and Gevers 2007).
//!
//! Every window i has its own prior π_i over the k components; the priors and
//! the posteriors are pulled towards their neighbours' mixtures
//! ([`NeighbourMixer`]) by the penalised likelihood L2 of (6.4). One iteration,
//! Algorithm 2 with the M-step corrected as in §5.3 (E24):
//!
//! 1. p_ij ∝ N(x_i; μ_j, Σ_j) π_ij (log domain);
//! 2. s_ij ∝ π_ij π_{N_i j};  3. q_ij ∝ p_ij p_{N_i j};
//! 4. evaluate L2 at (θ, π, p, s, q) and stop if |ΔL2| ≤ ε·|L2_prev| (ε = 1e-3,
//!    the E23 rule) or after `max_iter` (500) M-steps;
//! 5. M-step with w_ij = q_ij + q_{N_i j} on **x_i** (the printed y_i are the
//!    true labels): μ_j = Σ w x / Σ w, centred Σ_j = Σ w (x−μ)(x−μ)ᵀ / Σ w + reg·I;
//! 6. π_i = [½(q_i + q_{N_i}) + β(s_i + s_{N_i})] / (1 + 2β).
//!
//! **Uniform neighbours.** A row without neighbours (a one-window sequence)
//! mixes the uniform distribution u, and so do the ends of a sequence with
//! [`Boundary::UniformRemainder`], with weight δ_i. u carries no θ or π, so
//! the derivation of §5.3 gives, for such a row, w_i = (1 + δ_i) q_i +
//! Σ_l λ_il q_l (the part of ln Z_i no neighbour accounts for is bounded by
//! Jensen with q_i, as in plain EM) and
//! π_i = [½ w_i + β(s_i + Σ_l λ_il s_l)] / (1 + β(2 − δ_i)). For a row without
//! neighbours (δ = 1) that is w_i = 2 q_i and π_i = (q_i + β s_i)/(1 + β); with
//! the default [`Boundary::Renormalise`] every other row has δ = 0 and steps 5–6
//! are as printed. (Mixing u into w instead would hand every component weight
//! 1/k of the row, which inflates the covariances.)
//!
//! Labels are argmax_j q_ij (A32; [`MrfLabels::Posterior`] takes p instead).
//!
//! **Objective and monotonicity.** L2 is recorded per iteration in a closed
//! form that is exact at the state of step 4 (s and q are the maximisers given
//! θ and π, so each KL/entropy bracket collapses to a log-normaliser);
//! [`MrfEm::explicit_objective`] evaluates (6.4) term by term as its oracle.
//! L2 is **not** monotone (§5.3, §14.1): the M-step maximises the Jensen lower
//! bound L2 − G, where G ≥ 0 is the Jensen gap of the current state
//! ([`MrfEm::jensen_gap`]), and the weights q + q_N move responsibility across
//! terrain changes. The documented tolerance is **L2_{t+1} ≥ L2_t − G_t**:
//!
//! - exact for a symmetric kernel, i.e. [`Boundary::UniformRemainder`], on any
//!   sequences (property-tested);
//! - with the default renormalised ends, λ is not symmetric near a sequence
//!   end (for S = 2, λ_01 = 1 but λ_10 = ½); the bound held in every test
//!   whose sequence ends lie inside a terrain patch, but next to a change it
//!   can be exceeded (a drop of 3.0 against G = 1.5 on a 54-window path);
//! - posteriors that underflow to exact zeros hit the 1e-300 floors of §0,
//!   which then decide instead of the bound.
//!
//! ALGORITHMS.md's suggested 1e-6·|L2| does not hold: on random paths the
//! first iteration (π leaving the GMM's constant prior) lost up to 8× |L2| on
//! well-separated data, and later iterations up to 11 % on coherent paths (368
//! runs). Decreases smaller than ε·|L2| also end the run (step 4).
//!
//! **Initialisation.** From a converged GMM (§6.4.1): θ as given and
//! π_ij := π_j for every i. Random or k-means starts give poor MRF models, so
//! run [`GmmEm`](crate::GmmEm) first.
//!
//! **S = 0 (A33).** There are no neighbours and the updates are undefined; the
//! run is plain GMM-EM from the same model with the same `max_iter`, `tol` and
//! `ridge`, bit for bit, reported with π_i = π, s = π and q = p.
//!
//! **Sequences.** Rows are time ordered and may be several sequences (files);
//! neighbours never cross a boundary. Pass the sequence lengths (one `[n]` for
//! a single sequence).

mod kernel;
mod objective;

use rayon::prelude::*;
use terrain_dsp::{Gaussian, log_space};
use terrain_math::CheckError;

pub use kernel::{Boundary, NeighbourKernel, NeighbourMixer, neighbour_kernel};

use crate::defaults;
use crate::density::Densities;
use crate::error::{ClusterError, check_len, check_matrix, check_sequences, invalid};
use crate::fastmath::{LogSum, exp_in_place};
use crate::gmm_em::{GmmEmParams, StopRule, run_observed as gmm_run};
use crate::mixture::{GaussianMixture, gaussians_from_sums};
use crate::par::CHUNK_ROWS;
use crate::posteriors::Posteriors;
use objective::{ObjectiveState, explicit_objective, jensen_gap};

/// Which distribution gives the hard labels (A32).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum MrfLabels {
    /// argmax_j q_ij, the smoothed posterior (default, A32).
    #[default]
    Smoothed,
    /// argmax_j p_ij.
    Posterior,
}

/// Parameters of [`MrfEm::fit`]. Defaults (from [`crate::defaults`]): S = 2,
/// β = 0.5, Gaussian kernel σ = S/2 (A30), `max_iter` 500, `tol` 1e-3 with the
/// E23 rule, `ridge` 1e-6, labels from q (A32), renormalised ends (A31).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MrfEmParams {
    /// Total neighbour count S (both sides, even); 0 runs plain GMM-EM (A33).
    /// Usually the estimate of [`NeighbourSize`](crate::NeighbourSize).
    pub neighbours: usize,
    /// Smoothing weight β of the prior term, finite and ≥ 0.
    pub beta: f64,
    /// Shape of the neighbour weights.
    pub kernel: NeighbourKernel,
    /// Cap on M-steps.
    pub max_iter: usize,
    /// Relative stopping tolerance ε on L2, ≥ 0.
    pub tol: f64,
    /// Covariance ridge, ≥ 0.
    pub ridge: f64,
    /// Source of the hard labels.
    pub labels: MrfLabels,
    /// The stopping rule (E23).
    pub stop_rule: StopRule,
    /// Taps beyond a sequence end (A31).
    pub boundary: Boundary,
}

impl Default for MrfEmParams {
    fn default() -> Self {
        Self {
            neighbours: defaults::PCA_MRF_NEIGHBOURS,
            beta: defaults::MRF_BETA,
            kernel: NeighbourKernel::Gaussian,
            max_iter: defaults::EM_MAX_ITER,
            tol: defaults::EM_TOL,
            ridge: defaults::RIDGE,
            labels: MrfLabels::Smoothed,
            stop_rule: StopRule::Relative,
            boundary: Boundary::Renormalise,
        }
    }
}

impl MrfEmParams {
    /// S neighbours, every other field at its default.
    pub fn new(neighbours: usize) -> Self {
        Self {
            neighbours,
            ..Self::default()
        }
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClusterError> {
        if !self.neighbours.is_multiple_of(2) {
            return Err(invalid(
                "neighbours",
                self.neighbours,
                "S counts both sides and must be even",
            ));
        }
        if !(self.beta.is_finite() && self.beta >= 0.0) {
            return Err(invalid("beta", self.beta, "must be finite and ≥ 0"));
        }
        if !(self.tol.is_finite() && self.tol >= 0.0) {
            return Err(invalid("tol", self.tol, "must be finite and ≥ 0"));
        }
        if !(self.ridge.is_finite() && self.ridge >= 0.0) {
            return Err(invalid("ridge", self.ridge, "must be finite and ≥ 0"));
        }
        Ok(())
    }

    fn gmm(&self, init: &GaussianMixture) -> GmmEmParams {
        GmmEmParams {
            max_iter: self.max_iter,
            tol: self.tol,
            ridge: self.ridge,
            stop_rule: self.stop_rule,
            ..GmmEmParams::from_model(init.clone())
        }
    }
}

/// A fitted MRF-EM run.
#[derive(Debug, Clone, PartialEq)]
pub struct MrfEm {
    /// The final components θ (means, covariances).
    pub components: Vec<Gaussian>,
    /// The per-window priors π_i used in the final E-step.
    pub priors: Posteriors,
    /// p_i: posteriors under θ and π_i.
    pub posteriors: Posteriors,
    /// q_i ∝ p_i ⊙ p_{N_i}: the smoothed posteriors.
    pub smoothed: Posteriors,
    /// s_i ∝ π_i ⊙ π_{N_i}: the auxiliary prior distributions.
    pub auxiliary: Posteriors,
    /// Hard labels (argmax q by default, A32).
    pub labels: Vec<u32>,
    /// L2 (6.4) per iteration, at θ_0 … θ_T (for S = 0: the GMM log-likelihood).
    pub objective: Vec<f64>,
    /// M-steps performed, T.
    pub iterations: usize,
    /// Whether the stopping rule (rather than `max_iter`) ended the run.
    pub converged: bool,
    /// The neighbour count S used.
    pub neighbours: usize,
}

impl MrfEm {
    /// Runs MRF-EM on the row-major `n × d` matrix `x` whose rows form the
    /// time-ordered sequences of `sequence_lengths` (summing to n), starting from
    /// the (converged GMM) model `init`.
    ///
    /// Errors: invalid parameters or sequence lengths; a bad matrix; n < k;
    /// a model of another dimension; an empty component or a singular
    /// covariance in an M-step.
    pub fn fit(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        init: &GaussianMixture,
        params: &MrfEmParams,
    ) -> Result<MrfEm, ClusterError> {
        Self::fit_observed(x, d, sequence_lengths, init, params, &|_, _| {})
    }

    /// [`MrfEm::fit`], calling `observe(t, L2_t)` once per recorded objective,
    /// in order, as the run makes it (for progress displays; the result is the
    /// same). For S = 0 it sees the GMM log-likelihoods.
    pub fn fit_observed(
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        init: &GaussianMixture,
        params: &MrfEmParams,
        observe: &(dyn Fn(usize, f64) + Sync),
    ) -> Result<MrfEm, ClusterError> {
        params.validate()?;
        let n = check_matrix(x, d)?;
        check_sequences(sequence_lengths, n)?;
        let k = init.k();
        check_len("initial model dimension", init.dim(), d)?;
        if n < k {
            return Err(ClusterError::TooFewWindows {
                what: "MRF-EM",
                got: n,
                needed: k,
                k,
            });
        }
        if params.neighbours == 0 {
            let g = gmm_run(x, d, init.clone(), &params.gmm(init), observe)?;
            // The weights exactly (`repeat_row` would renormalise them).
            let priors = Posteriors::from_normalised(g.model.weights.repeat(n), k);
            return Ok(MrfEm {
                components: g.model.components,
                auxiliary: priors.clone(),
                priors,
                smoothed: g.posteriors.clone(),
                posteriors: g.posteriors,
                labels: g.labels,
                objective: g.log_likelihood,
                iterations: g.iterations,
                converged: g.converged,
                neighbours: 0,
            });
        }
        let mixer = NeighbourMixer::with_boundary(
            params.neighbours,
            params.kernel,
            params.boundary,
            sequence_lengths,
        )?;
        match k {
            1 => iterate::<1>(x, d, &mixer, init, params, observe),
            2 => iterate::<2>(x, d, &mixer, init, params, observe),
            3 => iterate::<3>(x, d, &mixer, init, params, observe),
            4 => iterate::<4>(x, d, &mixer, init, params, observe),
            5 => iterate::<5>(x, d, &mixer, init, params, observe),
            6 => iterate::<6>(x, d, &mixer, init, params, observe),
            7 => iterate::<7>(x, d, &mixer, init, params, observe),
            8 => iterate::<8>(x, d, &mixer, init, params, observe),
            _ => iterate::<0>(x, d, &mixer, init, params, observe),
        }
    }

    /// Number of components k.
    pub fn k(&self) -> usize {
        self.components.len()
    }

    /// L2 at the returned state.
    pub fn final_objective(&self) -> f64 {
        self.objective.last().copied().unwrap_or(f64::NEG_INFINITY)
    }

    /// A plain mixture with the final components and the mean prior
    /// (1/n) Σ_i π_i as weights, e.g. to score new windows without neighbours.
    pub fn mixture(&self) -> Result<GaussianMixture, ClusterError> {
        GaussianMixture::new(self.priors.column_sums(), self.components.clone())
    }

    /// (6.4) evaluated term by term at the returned state (θ, π, s, q; p is
    /// recomputed), the oracle of the closed form the iteration records. S must
    /// be positive; the data and sequences must be those of the fit.
    pub fn explicit_objective(
        &self,
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &MrfEmParams,
    ) -> Result<f64, ClusterError> {
        self.evaluate(x, d, sequence_lengths, params, explicit_objective)
    }

    /// The Jensen gap G ≥ 0 of the returned state: L2 after one more iteration
    /// is at least `final_objective() − G` (module docs). Slow (n·k·S logs);
    /// for tests and diagnostics. S must be positive; the data and sequences
    /// must be those of the fit.
    pub fn jensen_gap(
        &self,
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &MrfEmParams,
    ) -> Result<f64, ClusterError> {
        self.evaluate(x, d, sequence_lengths, params, jensen_gap)
    }

    /// `f` of the returned state, after checking that the data, sequences and
    /// parameters are those of the fit.
    fn evaluate(
        &self,
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &MrfEmParams,
        f: fn(&[f64], usize, &NeighbourMixer, &ObjectiveState<'_>) -> f64,
    ) -> Result<f64, ClusterError> {
        let mixer = self.check_state(x, d, sequence_lengths, params)?;
        Ok(f(x, d, &mixer, &self.state(params)))
    }

    fn state<'a>(&'a self, params: &MrfEmParams) -> ObjectiveState<'a> {
        ObjectiveState {
            components: &self.components,
            priors: &self.priors,
            s: &self.auxiliary,
            q: &self.smoothed,
            beta: params.beta,
        }
    }

    fn check_state(
        &self,
        x: &[f64],
        d: usize,
        sequence_lengths: &[usize],
        params: &MrfEmParams,
    ) -> Result<NeighbourMixer, ClusterError> {
        let n = check_matrix(x, d)?;
        check_sequences(sequence_lengths, n)?;
        if n != self.priors.len() || d != self.components[0].dim() {
            return Err(ClusterError::Check(CheckError::Length {
                what: "feature matrix (rows of the fit)",
                got: n,
                expected: self.priors.len(),
            }));
        }
        NeighbourMixer::with_boundary(
            self.neighbours,
            params.kernel,
            params.boundary,
            sequence_lengths,
        )
    }
}

/// `o` ← a ⊙ m normalised to sum 1 (multiplying by the reciprocal of the sum;
/// a zero sum gives the uniform row, like `log_space::normalize`); adds
/// ln max(Z, 1e-300) of the normaliser Z to `acc`. `K` as in
/// [`kernel::RowTaps::mix_into`].
#[inline]
fn product_normalise<const K: usize>(acc: &mut LogSum, a: &[f64], m: &[f64], o: &mut [f64]) {
    let k = if K > 0 { K } else { o.len() };
    let (a, m, o) = (&a[..k], &m[..k], &mut o[..k]);
    let mut z = 0.0;
    for j in 0..k {
        o[j] = a[j] * m[j];
        z += o[j];
    }
    if z > 0.0 && z.is_finite() {
        let inv = 1.0 / z;
        o.iter_mut().for_each(|v| *v *= inv);
    } else {
        log_space::normalize(o);
    }
    acc.add(z.max(log_space::PROB_FLOOR));
}

/// Step 1: p_ij ∝ N_ij π_ij into `p`; returns Σ_i ln Σ_j N_ij π_ij. Computed as
/// exp(ln N_ij − max_j ln N_ij)·π_ij with π floored at 1e-300 (so the row sum
/// is ≥ 1e-300), which equals the log-domain softmax of ln N + ln max(π, 1e-300)
/// without n·k logarithms.
fn e_step<const K: usize>(
    dens: &Densities,
    x: &[f64],
    d: usize,
    pi: &[f64],
    p: &mut [f64],
    k: usize,
) -> f64 {
    let k = if K > 0 { K } else { k };
    let zero = vec![0.0; k];
    let parts: Vec<(f64, LogSum)> = p
        .par_chunks_mut(CHUNK_ROWS * k)
        .zip(pi.par_chunks(CHUNK_ROWS * k))
        .zip(x.par_chunks(CHUNK_ROWS * d))
        .map(|((ps, pis), xs)| {
            dens.eval_rows(xs, &zero, ps);
            // ln N has no −∞/NaN (finite data, positive-definite Σ).
            let mut max_sum = 0.0;
            for pr in ps.chunks_exact_mut(k) {
                let m = pr.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                pr.iter_mut().for_each(|v| *v -= m);
                max_sum += m;
            }
            exp_in_place(ps);
            let mut logs = LogSum::new();
            for (pr, pir) in ps.chunks_exact_mut(k).zip(pis.chunks_exact(k)) {
                let mut z = 0.0;
                for j in 0..k {
                    pr[j] *= pir[j].max(log_space::PROB_FLOOR);
                    z += pr[j];
                }
                // z ≥ 1e-300: the maximum entry contributes 1·π ≥ 1e-300.
                let inv = 1.0 / z;
                pr.iter_mut().for_each(|v| *v *= inv);
                logs.add(z);
            }
            (max_sum, logs)
        })
        .collect();
    parts.into_iter().map(|(m, l)| m + l.value()).sum()
}

/// Per-chunk state of the fused steps 5–6: scratch rows, and the M-step's
/// first-pass sums Σ_i w_ij and Σ_i w_ij x_i.
struct MStepSums {
    qn: Vec<f64>,
    sn: Vec<f64>,
    totals: Vec<f64>,
    sums: Vec<f64>,
}

/// Steps 1–6 from `init` (S > 0). `K` is k when monomorphised for small k
/// (the row loops unroll), or 0 for any k.
fn iterate<const K: usize>(
    x: &[f64],
    d: usize,
    mixer: &NeighbourMixer,
    init: &GaussianMixture,
    params: &MrfEmParams,
    observe: &(dyn Fn(usize, f64) + Sync),
) -> Result<MrfEm, ClusterError> {
    let n = x.len() / d;
    let k = if K > 0 { K } else { init.k() };
    let beta = params.beta;
    let scale = 1.0 / (1.0 + 2.0 * beta);
    let mut components = init.components.clone();
    let mut pi = init.weights.repeat(n);
    let mut p = vec![0.0; n * k];
    let mut s = vec![0.0; n * k];
    let mut q = vec![0.0; n * k];
    let mut w = vec![0.0; n * k];
    let mut history: Vec<f64> = Vec::new();
    let mut converged = false;
    for t in 0..=params.max_iter {
        // 1. p ∝ N ⊙ π.
        let l1 = e_step::<K>(&Densities::new(&components), x, d, &pi, &mut p, k);
        // 2. s ∝ π ⊙ π_N and 3. q ∝ p ⊙ p_N, in one pass; each gives Σ_i ln Z_i.
        let parts = mixer.rows2(
            &mut s,
            &mut q,
            k,
            || (LogSum::new(), LogSum::new(), vec![0.0; k]),
            |(ls, lq, m), taps, so, qo| {
                let i = taps.i;
                taps.mix_into::<K>(&pi, k, m);
                product_normalise::<K>(ls, &pi[i * k..(i + 1) * k], m, so);
                taps.mix_into::<K>(&p, k, m);
                product_normalise::<K>(lq, &p[i * k..(i + 1) * k], m, qo);
            },
        );
        let (ls, lq) = parts.into_iter().fold((0.0, 0.0), |(a, b), (x, y, _)| {
            (a + x.value(), b + y.value())
        });
        // 4. L2 in closed form (see `objective`).
        let l2 = l1 + beta * ls + 0.5 * lq;
        if !l2.is_finite() {
            return Err(ClusterError::Check(CheckError::NonFinite {
                what: "MRF objective (index: iteration)",
                index: t,
                width: 1,
                value: l2,
            }));
        }
        observe(t, l2);
        let stop = history
            .last()
            .is_some_and(|&prev: &f64| params.stop_rule.stops(prev, l2, params.tol));
        history.push(l2);
        if stop {
            converged = true;
            break;
        }
        if t == params.max_iter {
            break;
        }
        // 5. w = q + q_N, with the M-step's first pass, and 6. π =
        // [½ (q + q_N) + β (s + s_N)] / (1 + 2β), in one pass (π's update does
        // not depend on the new θ). A uniform part δ of a row's mixture
        // carries no θ: w = (1 + δ) q + Σ_l λ_il q_l and the π normaliser is
        // 1 + β (2 − δ) (module docs); δ = 0 except for rows without
        // neighbours and `Boundary::UniformRemainder` ends.
        let parts = mixer.rows2(
            &mut w,
            &mut pi,
            k,
            || MStepSums {
                qn: vec![0.0; k],
                sn: vec![0.0; k],
                totals: vec![0.0; k],
                sums: vec![0.0; k * d],
            },
            |acc, taps, wo, po| {
                let i = taps.i;
                taps.mix_neighbours::<K>(&q, k, &mut acc.qn);
                taps.mix_neighbours::<K>(&s, k, &mut acc.sn);
                let delta = taps.uniform_weight();
                let (own, scale) = if delta > 0.0 {
                    (1.0 + delta, 1.0 / (1.0 + beta * (2.0 - delta)))
                } else {
                    (1.0, scale)
                };
                let (qi, si) = (&q[i * k..(i + 1) * k], &s[i * k..(i + 1) * k]);
                let row = &x[i * d..(i + 1) * d];
                for j in 0..k {
                    let wij = own * qi[j] + acc.qn[j];
                    wo[j] = wij;
                    po[j] = (0.5 * wij + beta * (si[j] + acc.sn[j])) * scale;
                    acc.totals[j] += wij;
                    for (a, v) in acc.sums[j * d..(j + 1) * d].iter_mut().zip(row) {
                        *a += wij * v;
                    }
                }
            },
        );
        let mut totals = vec![0.0; k];
        let mut sums = vec![0.0; k * d];
        for part in parts {
            totals
                .iter_mut()
                .zip(&part.totals)
                .for_each(|(a, b)| *a += b);
            sums.iter_mut().zip(&part.sums).for_each(|(a, b)| *a += b);
        }
        components = gaussians_from_sums(x, d, &w, totals, sums, params.ridge, t + 1)?.1;
    }
    let posteriors = Posteriors::from_normalised(p, k);
    let smoothed = Posteriors::from_normalised(q, k);
    let labels = match params.labels {
        MrfLabels::Smoothed => smoothed.labels(),
        MrfLabels::Posterior => posteriors.labels(),
    };
    Ok(MrfEm {
        components,
        priors: Posteriors::from_normalised(pi, k),
        posteriors,
        smoothed,
        auxiliary: Posteriors::from_normalised(s, k),
        labels,
        iterations: history.len() - 1,
        objective: history,
        converged,
        neighbours: params.neighbours,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gmm_em::{GmmEm, GmmInit};
    use terrain_math::kmeans::KMeansInit;

    /// Two 2-D classes in runs of 15 windows, noisy enough that the GMM errs.
    fn path() -> (Vec<f64>, Vec<u32>) {
        let mut x = vec![];
        let mut truth = vec![];
        for i in 0..150usize {
            let c = (i / 15) % 2;
            let t = i as f64;
            let noise = [
                (t * 12.9898).sin() * 43758.5453 % 1.0,
                (t * 78.233).sin() * 12345.678 % 1.0,
            ];
            x.extend([c as f64 * 1.5 + 1.2 * noise[0], 0.8 * noise[1]]);
            truth.push(c as u32);
        }
        (x, truth)
    }

    fn gmm(x: &[f64]) -> GmmEm {
        GmmEm::fit(
            x,
            2,
            &GmmEmParams::new(2).with_init(GmmInit::KMeans(KMeansInit::Kkz)),
        )
        .unwrap()
    }

    #[test]
    fn params_rules() {
        assert!(MrfEmParams::default().validate().is_ok());
        let field = |p: MrfEmParams| match p.validate() {
            Err(ClusterError::Check(CheckError::InvalidParam { field, .. })) => field,
            other => panic!("{other:?}"),
        };
        assert_eq!(field(MrfEmParams::new(3)), "neighbours");
        assert_eq!(
            field(MrfEmParams {
                beta: -0.1,
                ..MrfEmParams::default()
            }),
            "beta"
        );
        assert_eq!(
            field(MrfEmParams {
                tol: f64::INFINITY,
                ..MrfEmParams::default()
            }),
            "tol"
        );
        assert_eq!(
            field(MrfEmParams {
                ridge: -1.0,
                ..MrfEmParams::default()
            }),
            "ridge"
        );
    }

    #[test]
    fn objective_closed_form_matches_the_explicit_sum() {
        let (x, _) = path();
        let g = gmm(&x);
        for s in [2, 4, 8] {
            for max_iter in [0, 1, 5] {
                let p = MrfEmParams {
                    max_iter,
                    tol: 0.0,
                    ..MrfEmParams::new(s)
                };
                let m = MrfEm::fit(&x, 2, &[70, 80], &g.model, &p).unwrap();
                let explicit = m.explicit_objective(&x, 2, &[70, 80], &p).unwrap();
                let fast = m.final_objective();
                assert!(
                    (explicit - fast).abs() <= 1e-10 * fast.abs(),
                    "S={s} T={max_iter}: {explicit} vs {fast}"
                );
            }
        }
    }

    #[test]
    fn the_observer_sees_every_recorded_objective_in_order() {
        let (x, _) = path();
        let g = gmm(&x);
        for s in [0, 4] {
            let p = MrfEmParams::new(s);
            let seen = std::sync::Mutex::new(Vec::new());
            let m = MrfEm::fit_observed(&x, 2, &[70, 80], &g.model, &p, &|t, l| {
                seen.lock().unwrap().push((t, l));
            })
            .unwrap();
            let expected: Vec<(usize, f64)> = m.objective.iter().copied().enumerate().collect();
            assert_eq!(seen.into_inner().unwrap(), expected, "S = {s}");
            assert_eq!(m, MrfEm::fit(&x, 2, &[70, 80], &g.model, &p).unwrap());
        }
    }

    #[test]
    fn mrf_smooths_and_objective_respects_the_jensen_bound() {
        let (x, truth) = path();
        let g = gmm(&x);
        let p = MrfEmParams::new(8);
        let m = MrfEm::fit(&x, 2, &[150], &g.model, &p).unwrap();
        for t in 0..m.iterations {
            let at_t = MrfEm::fit(
                &x,
                2,
                &[150],
                &g.model,
                &MrfEmParams {
                    max_iter: t,
                    tol: 0.0,
                    ..p
                },
            )
            .unwrap();
            assert_eq!(at_t.final_objective(), m.objective[t]);
            let gap = at_t.jensen_gap(&x, 2, &[150], &p).unwrap();
            assert!(gap >= 0.0);
            assert!(
                m.objective[t + 1] >= m.objective[t] - gap,
                "t = {t}: {:?}, gap {gap}",
                m.objective
            );
        }
        let agree = |l: &[u32]| {
            let a = l.iter().zip(&truth).filter(|(a, b)| a == b).count();
            a.max(l.len() - a)
        };
        assert!(
            agree(&m.labels) >= agree(&g.labels),
            "{} vs {}",
            agree(&m.labels),
            agree(&g.labels)
        );
        for r in m
            .priors
            .rows()
            .chain(m.smoothed.rows())
            .chain(m.auxiliary.rows())
            .chain(m.posteriors.rows())
        {
            assert!((r.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn options_keep_the_closed_form_and_the_bound() {
        let (x, _) = path();
        let g = gmm(&x);
        for (kernel, boundary) in [
            (NeighbourKernel::GaussianNarrow, Boundary::Renormalise),
            (NeighbourKernel::Tent, Boundary::UniformRemainder),
            (NeighbourKernel::Box, Boundary::UniformRemainder),
        ] {
            let p = MrfEmParams {
                kernel,
                boundary,
                tol: 0.0,
                max_iter: 4,
                ..MrfEmParams::new(6)
            };
            let m = MrfEm::fit(&x, 2, &[70, 1, 79], &g.model, &p).unwrap();
            let e = m.explicit_objective(&x, 2, &[70, 1, 79], &p).unwrap();
            assert!(
                (e - m.final_objective()).abs() <= 1e-10 * e.abs(),
                "{kernel:?} {boundary:?}"
            );
            let before = MrfEm::fit(
                &x,
                2,
                &[70, 1, 79],
                &g.model,
                &MrfEmParams { max_iter: 3, ..p },
            )
            .unwrap();
            let gap = before.jensen_gap(&x, 2, &[70, 1, 79], &p).unwrap();
            assert!(m.objective[4] >= m.objective[3] - gap - 1e-12 * m.objective[3].abs());
        }
        let printed = MrfEmParams {
            stop_rule: StopRule::PrintedRatio,
            ..MrfEmParams::new(4)
        };
        let m = MrfEm::fit(&x, 2, &[150], &g.model, &printed).unwrap();
        assert!(m.converged && m.iterations <= 2);
    }

    #[test]
    fn zero_neighbours_is_the_gmm_bit_for_bit() {
        let (x, _) = path();
        let g0 = gmm(&x);
        let init = GaussianMixture::from_labels(&x, 2, &g0.labels, 2, 1e-6).unwrap();
        let m = MrfEm::fit(&x, 2, &[150], &init, &MrfEmParams::new(0)).unwrap();
        let g = GmmEm::fit(&x, 2, &GmmEmParams::from_model(init)).unwrap();
        assert_eq!(m.components, g.model.components);
        assert_eq!(m.posteriors, g.posteriors);
        assert_eq!(m.smoothed, g.posteriors);
        assert_eq!(m.labels, g.labels);
        assert_eq!(m.objective, g.log_likelihood);
        assert_eq!(m.priors.row(77), g.model.weights.as_slice());
    }

    #[test]
    fn input_errors() {
        let (x, _) = path();
        let g = gmm(&x);
        assert!(MrfEm::fit(&x, 2, &[100], &g.model, &MrfEmParams::new(2)).is_err());
        assert!(MrfEm::fit(&x, 2, &[150, 0], &g.model, &MrfEmParams::new(2)).is_err());
        assert!(MrfEm::fit(&x[..2], 2, &[1], &g.model, &MrfEmParams::new(2)).is_err());
        assert!(MrfEm::fit(&x, 1, &[300], &g.model, &MrfEmParams::new(2)).is_err());
    }
}
