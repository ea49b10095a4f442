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
//! **Guards (issue 14): a run that cannot end below its start without saying
//! so.** Every iterate t is checked after its steps 1–4, and what the checks
//! find is in [`MrfEm::checks`] ([`MrfChecks`]):
//!
//! - *Vanishing components.* A component **vanishes** at t when it labelled
//!   at least one window at the start (argmax of p_0, which is the GMM's
//!   posterior: π_0 is the GMM's constant prior) and labels none at t (labels
//!   as [`MrfLabels`] says); an M-step whose weight Σ_i w_ij of a component
//!   is 0 (the former [`ClusterError::EmptyComponent`]) is the extreme case.
//!   With the default [`VanishRule::LastGood`] the run stops and returns the
//!   last iterate at which no component had vanished (θ and π kept by a
//!   buffer swap, p, s and q recomputed from them, so the result equals a run
//!   with `max_iter` set to that iterate); if q_0 already loses one, iterate 0
//!   is returned and [`MrfChecks::below_start`] is true, so a pipeline can
//!   fall back to its GMM start and say so. [`VanishRule::Continue`] keeps
//!   iterating and only counts (a zero-weight M-step is then an error, as
//!   before).
//! - *Objective decreases.* L2 is not monotone (above), and its exact
//!   tolerance (the Jensen gap) costs n·k·S logarithms per iterate, so the
//!   per-iteration check uses the relative tolerance
//!   [`MrfEmParams::decrease_tol`] (default 1e-3, the ε of the stopping rule):
//!   a decrease L2_t < L2_{t−1} − decrease_tol·|L2_{t−1}| at t ≥ 2 is counted,
//!   with the largest relative drop. Iteration 1 is exempt: L2_0 is evaluated
//!   at the GMM's constant prior, which the first M-step leaves by design
//!   (drops of up to 8·|L2| measured there). With the default
//!   [`DecreaseRule::Count`] the run goes on; [`DecreaseRule::LastGood`]
//!   stops it and returns the iterate before the decrease.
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

/// What MRF-EM does when a component vanishes (module docs, "Guards").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum VanishRule {
    /// Stop and return the last iterate at which no component had vanished
    /// (default).
    #[default]
    LastGood,
    /// Keep iterating and only count; a zero-weight M-step is an error.
    Continue,
}

impl VanishRule {
    /// The name used in reports and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            VanishRule::LastGood => "last-good",
            VanishRule::Continue => "continue",
        }
    }
}

/// What MRF-EM does when L2 decreases beyond `decrease_tol` (module docs,
/// "Guards").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum DecreaseRule {
    /// Count the decrease and go on (default: L2 is not monotone, §5.3).
    #[default]
    Count,
    /// Stop and return the iterate before the decrease.
    LastGood,
}

/// Why a run stopped early and returned an earlier iterate.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum MrfStop {
    /// These components (alive at the start) labelled no window at `iteration`.
    Vanished {
        /// The first iterate with a vanished component.
        iteration: usize,
        /// The components that vanished there.
        components: Vec<usize>,
    },
    /// The M-step after `iteration` gave `component` a total weight of 0.
    EmptyWeight {
        /// The iterate whose M-step failed.
        iteration: usize,
        /// The component.
        component: usize,
    },
    /// L2 fell by `relative`·|L2_{t−1}| at `iteration` ([`DecreaseRule::LastGood`]).
    Decrease {
        /// The iterate with the decrease.
        iteration: usize,
        /// The drop relative to |L2| before it.
        relative: f64,
    },
}

impl std::fmt::Display for MrfStop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MrfStop::Vanished {
                iteration,
                components,
            } => write!(
                f,
                "component(s) {components:?} labelled no window at iteration {iteration}"
            ),
            MrfStop::EmptyWeight {
                iteration,
                component,
            } => write!(
                f,
                "the M-step after iteration {iteration} left component {component} with weight 0"
            ),
            MrfStop::Decrease {
                iteration,
                relative,
            } => write!(f, "L2 fell by {relative:.3e}·|L2| at iteration {iteration}"),
        }
    }
}

/// What the per-iteration checks found (module docs, "Guards"). Serialised
/// as it is into `terrain-cluster`'s JSON report (`stopped` as its text).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct MrfChecks {
    /// Components that label at least one window at the start (argmax p_0,
    /// the GMM posterior).
    pub start_clusters: usize,
    /// Components that label at least one window in the returned state.
    pub final_clusters: usize,
    /// Iterates at which some component had vanished (with
    /// [`VanishRule::LastGood`] at most 1: the run stops there).
    pub vanished_iterates: usize,
    /// Distinct components that vanished at some iterate.
    pub vanished: Vec<usize>,
    /// L2 decreases beyond `decrease_tol` (t ≥ 2).
    pub decreases: usize,
    /// The largest of them, relative to |L2| before it (0 if none).
    pub largest_decrease: f64,
    /// Set when the run stopped early and returned an earlier iterate.
    #[serde(serialize_with = "stop_text")]
    pub stopped: Option<MrfStop>,
}

/// `stopped` in a report: why, as the sentence [`MrfStop`] displays.
fn stop_text<S: serde::Serializer>(stop: &Option<MrfStop>, s: S) -> Result<S::Ok, S::Error> {
    match stop {
        Some(stop) => s.serialize_some(&stop.to_string()),
        None => s.serialize_none(),
    }
}

impl MrfChecks {
    /// Whether the returned state labels fewer clusters than the GMM start
    /// (only possible when iterate 0 already lost one, or with
    /// [`VanishRule::Continue`]): the caller should fall back to the start.
    pub fn below_start(&self) -> bool {
        self.final_clusters < self.start_clusters
    }
}

/// Parameters of [`MrfEm::fit`]. Defaults (from [`crate::defaults`]): S = 2,
/// β = 0.5, Gaussian kernel σ = S/2 (A30), `max_iter` 500, `tol` 1e-3 with the
/// E23 rule, `ridge` 1e-6, labels from q (A32), renormalised ends (A31); stop
/// at the last good iterate when a component vanishes, count L2 decreases
/// beyond 1e-3·|L2| (module docs, "Guards").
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
    /// What a vanishing component does.
    pub vanish: VanishRule,
    /// What an L2 decrease beyond `decrease_tol` does.
    pub on_decrease: DecreaseRule,
    /// Relative tolerance of the per-iteration decrease check, finite, ≥ 0.
    pub decrease_tol: f64,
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
            vanish: VanishRule::LastGood,
            on_decrease: DecreaseRule::Count,
            decrease_tol: defaults::EM_TOL,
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
        if !(self.decrease_tol.is_finite() && self.decrease_tol >= 0.0) {
            return Err(invalid(
                "decrease_tol",
                self.decrease_tol,
                "must be finite and ≥ 0",
            ));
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
    /// What the per-iteration checks found, and whether the run stopped
    /// early (module docs, "Guards").
    pub checks: MrfChecks,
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
            let checks = MrfChecks {
                start_clusters: label_counts_of(&init.posteriors(x, d)?.0.labels(), k),
                final_clusters: label_counts_of(&g.labels, k),
                ..MrfChecks::default()
            };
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
                checks,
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

/// Windows labelled by each component: argmax of each row of `z` (`n × k`),
/// ties to the lowest index as in [`Posteriors::labels`].
fn label_counts(z: &[f64], k: usize) -> Vec<usize> {
    let mut counts = vec![0usize; k];
    for r in z.chunks_exact(k) {
        counts[log_space::argmax(r)] += 1;
    }
    counts
}

/// Steps 1–3 at (θ, π): p, s and q into their buffers; returns L2 in closed
/// form (step 4, see `objective`).
#[allow(clippy::too_many_arguments)]
fn expect<const K: usize>(
    x: &[f64],
    d: usize,
    mixer: &NeighbourMixer,
    components: &[Gaussian],
    pi: &[f64],
    beta: f64,
    p: &mut [f64],
    s: &mut [f64],
    q: &mut [f64],
) -> f64 {
    let k = if K > 0 { K } else { components.len() };
    // 1. p ∝ N ⊙ π.
    let l1 = e_step::<K>(&Densities::new(components), x, d, pi, p, k);
    // 2. s ∝ π ⊙ π_N and 3. q ∝ p ⊙ p_N, in one pass; each gives Σ_i ln Z_i.
    let p: &[f64] = p;
    let parts = mixer.rows2(
        s,
        q,
        k,
        || (LogSum::new(), LogSum::new(), vec![0.0; k]),
        |(ls, lq, m), taps, so, qo| {
            let i = taps.i;
            taps.mix_into::<K>(pi, k, m);
            product_normalise::<K>(ls, &pi[i * k..(i + 1) * k], m, so);
            taps.mix_into::<K>(p, k, m);
            product_normalise::<K>(lq, &p[i * k..(i + 1) * k], m, qo);
        },
    );
    let (ls, lq) = parts.into_iter().fold((0.0, 0.0), |(a, b), (x, y, _)| {
        (a + x.value(), b + y.value())
    });
    // 4. L2 in closed form (see `objective`).
    l1 + beta * ls + 0.5 * lq
}

/// Steps 1–6 from `init` (S > 0), with the guards of the module docs. `K` is
/// k when monomorphised for small k (the row loops unroll), or 0 for any k.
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
    // The last good iterate's θ and π: the M-step writes the new π into
    // `pi_next` and the buffers swap, so the previous π survives unchanged.
    let mut good_components = components.clone();
    let mut pi_next = vec![0.0; n * k];
    let mut p = vec![0.0; n * k];
    let mut s = vec![0.0; n * k];
    let mut q = vec![0.0; n * k];
    let mut w = vec![0.0; n * k];
    let mut history: Vec<f64> = Vec::new();
    let mut converged = false;
    let mut checks = MrfChecks::default();
    let mut start_alive = vec![false; k];
    for t in 0..=params.max_iter {
        let l2 = expect::<K>(x, d, mixer, &components, &pi, beta, &mut p, &mut s, &mut q);
        if !l2.is_finite() {
            return Err(ClusterError::Check(CheckError::NonFinite {
                what: "MRF objective (index: iteration)",
                index: t,
                width: 1,
                value: l2,
            }));
        }
        if t == 0 {
            // p_0 is the GMM's posterior (π_0 is its constant prior).
            start_alive = label_counts(&p, k).iter().map(|&c| c > 0).collect();
            checks.start_clusters = start_alive.iter().filter(|&&a| a).count();
        }
        let counts = label_counts(
            match params.labels {
                MrfLabels::Smoothed => &q,
                MrfLabels::Posterior => &p,
            },
            k,
        );
        let vanished: Vec<usize> = (0..k)
            .filter(|&j| start_alive[j] && counts[j] == 0)
            .collect();
        let mut stop_here = None;
        if !vanished.is_empty() {
            checks.vanished_iterates += 1;
            for &j in &vanished {
                if !checks.vanished.contains(&j) {
                    checks.vanished.push(j);
                }
            }
            if params.vanish == VanishRule::LastGood && t > 0 {
                stop_here = Some(MrfStop::Vanished {
                    iteration: t,
                    components: vanished,
                });
            }
        }
        if let Some(&prev) = history.last()
            && t >= 2
        {
            let relative = (prev - l2) / prev.abs().max(f64::MIN_POSITIVE);
            if relative > params.decrease_tol {
                checks.decreases += 1;
                checks.largest_decrease = checks.largest_decrease.max(relative);
                if stop_here.is_none() && params.on_decrease == DecreaseRule::LastGood {
                    stop_here = Some(MrfStop::Decrease {
                        iteration: t,
                        relative,
                    });
                }
            }
        }
        if let Some(stop) = stop_here {
            // Back to iterate t − 1: θ and π were kept, p, s and q are
            // recomputed (deterministically, so L2 is the recorded one).
            components = std::mem::take(&mut good_components);
            std::mem::swap(&mut pi, &mut pi_next);
            expect::<K>(x, d, mixer, &components, &pi, beta, &mut p, &mut s, &mut q);
            checks.stopped = Some(stop);
            break;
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
            &mut pi_next,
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
        match gaussians_from_sums(x, d, &w, totals, sums, params.ridge, t + 1) {
            Ok((_, next)) => {
                good_components = std::mem::replace(&mut components, next);
                std::mem::swap(&mut pi, &mut pi_next);
            }
            Err(ClusterError::EmptyComponent { component, .. })
                if params.vanish == VanishRule::LastGood =>
            {
                // θ, π, p, s and q are still iterate t's.
                if !checks.vanished.contains(&component) {
                    checks.vanished.push(component);
                }
                checks.stopped = Some(MrfStop::EmptyWeight {
                    iteration: t,
                    component,
                });
                break;
            }
            Err(e) => return Err(e),
        }
    }
    let posteriors = Posteriors::from_normalised(p, k);
    let smoothed = Posteriors::from_normalised(q, k);
    let labels = match params.labels {
        MrfLabels::Smoothed => smoothed.labels(),
        MrfLabels::Posterior => posteriors.labels(),
    };
    checks.final_clusters = label_counts_of(&labels, k);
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
        checks,
    })
}

/// Components that label at least one window.
fn label_counts_of(labels: &[u32], k: usize) -> usize {
    let mut seen = vec![false; k];
    for &l in labels {
        if let Some(v) = seen.get_mut(l as usize) {
            *v = true;
        }
    }
    seen.iter().filter(|&&v| v).count()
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
        assert_eq!(
            field(MrfEmParams {
                decrease_tol: f64::NAN,
                ..MrfEmParams::default()
            }),
            "decrease_tol"
        );
        let d = MrfEmParams::default();
        assert_eq!(
            (d.vanish, d.on_decrease, d.decrease_tol),
            (VanishRule::LastGood, DecreaseRule::Count, 1e-3)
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
        // Measured: MRF 139 of 150 windows, the GMM 119 (issue 14: `>=`
        // alone passes an MRF that changes nothing). At least 10 more.
        assert!(
            agree(&m.labels) >= agree(&g.labels) + 10,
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
