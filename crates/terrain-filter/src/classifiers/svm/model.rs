//! The fitted one-vs-one SVM: support vectors grouped by class, LIBSVM's
//! coefficient layout, one ρ and one Platt sigmoid per pair; the posterior of
//! one window without allocation; serde with validation.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::coupling::{couple, coupling_scratch_len};
use super::folds::CvSplit;
use super::kernel::{SupportBlocks, dot};
use super::params::Coupling;
use super::platt::{PlattReport, PlattSigmoid};
use crate::classifier::{
    ClassifierResult, PosteriorClassifier, check_input, check_row, check_shape,
};
use terrain_math::CheckError;

use crate::error::{ClassifierError, check_finite, check_len, invalid};

/// LIBSVM's `min_prob`: pairwise probabilities are clamped to [1e-7, 1 − 1e-7].
pub const MIN_PAIRWISE_PROB: f64 = 1e-7;

/// An RBF C-SVC trained one-vs-one, with Platt sigmoids and Wu–Lin–Weng
/// coupling (ALGORITHMS.md §2.1); fitted by [`Fit`](crate::Fit) with
/// [`SvmParams`](super::SvmParams).
///
/// Pairs are ordered (0,1), (0,2), …, (0,k−1), (1,2), …, (k−2,k−1), as in LIBSVM
/// and scikit-learn's `decision_function_shape="ovo"`; a positive decision value
/// of pair (i, j) favours class i. Support vectors are grouped by class, in
/// training-row order within a class (scikit-learn's `support_` order).
#[derive(Debug, Clone, PartialEq)]
pub struct Svm {
    n_classes: usize,
    dim: usize,
    gamma: f64,
    coupling: Coupling,
    sv_start: Vec<usize>,
    support_vectors: Vec<f64>,
    support_indices: Vec<u32>,
    dual_coef: Vec<f64>,
    rho: Vec<f64>,
    sigmoids: Vec<PlattSigmoid>,
    report: SvmFitReport,
    blocks: SupportBlocks,
}

/// What happened while fitting, per pair (in pair order).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SvmFitReport {
    /// One entry per pair.
    pub pairs: Vec<PairReport>,
}

/// Fit diagnostics of one pairwise machine.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairReport {
    /// The pair (i, j), i < j.
    pub classes: [u32; 2],
    /// Training rows of the pair.
    pub rows: usize,
    /// Support vectors of the final machine.
    pub support_vectors: usize,
    /// Of which at the bound C.
    pub bounded_support_vectors: usize,
    /// SMO iterations of the final machine.
    pub iterations: usize,
    /// Whether the final machine reached the tolerance.
    pub converged: bool,
    /// The internal-CV split used.
    pub cv_split: CvSplit,
    /// SMO iterations summed over the internal-CV machines.
    pub cv_iterations: usize,
    /// Whether every internal-CV machine reached the tolerance.
    pub cv_converged: bool,
    /// Internal-CV folds whose training part held one class only (their
    /// held-out decision values are ±1, as in LIBSVM).
    pub cv_degenerate_folds: usize,
    /// The Platt fit.
    pub platt: PlattReport,
    /// Kernel rows computed for the pair (CV and final machines together).
    pub kernel_rows: u64,
}

/// The serialised form (also what [`Svm::validate`] checks).
#[derive(Serialize)]
struct StateRef<'a> {
    n_classes: usize,
    dim: usize,
    gamma: f64,
    coupling: Coupling,
    sv_start: &'a [usize],
    support_vectors: &'a [f64],
    support_indices: &'a [u32],
    dual_coef: &'a [f64],
    rho: &'a [f64],
    sigmoids: &'a [PlattSigmoid],
    report: &'a SvmFitReport,
}

impl Serialize for Svm {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        StateRef {
            n_classes: self.n_classes,
            dim: self.dim,
            gamma: self.gamma,
            coupling: self.coupling,
            sv_start: &self.sv_start,
            support_vectors: &self.support_vectors,
            support_indices: &self.support_indices,
            dual_coef: &self.dual_coef,
            rho: &self.rho,
            sigmoids: &self.sigmoids,
            report: &self.report,
        }
        .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Svm {
    /// Deserialises and [validates](Svm::validate): shapes, finiteness, class
    /// grouping.
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Svm::from_parts(SvmParts::deserialize(d)?).map_err(serde::de::Error::custom)
    }
}

/// Everything a model is made of: the input of the crate-internal constructor,
/// and the serialised form read back (the fields of [`StateRef`], in its order).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SvmParts {
    pub n_classes: usize,
    pub dim: usize,
    pub gamma: f64,
    pub coupling: Coupling,
    pub sv_start: Vec<usize>,
    pub support_vectors: Vec<f64>,
    pub support_indices: Vec<u32>,
    pub dual_coef: Vec<f64>,
    pub rho: Vec<f64>,
    pub sigmoids: Vec<PlattSigmoid>,
    /// Absent in files written before the report existed.
    #[serde(default)]
    pub report: SvmFitReport,
}

impl Svm {
    /// Validates, then builds the prediction layout.
    pub(crate) fn from_parts(p: SvmParts) -> Result<Self, ClassifierError> {
        let mut svm = Svm {
            n_classes: p.n_classes,
            dim: p.dim,
            gamma: p.gamma,
            coupling: p.coupling,
            sv_start: p.sv_start,
            support_vectors: p.support_vectors,
            support_indices: p.support_indices,
            dual_coef: p.dual_coef,
            rho: p.rho,
            sigmoids: p.sigmoids,
            report: p.report,
            blocks: SupportBlocks::default(),
        };
        svm.validate()?;
        svm.blocks = SupportBlocks::new(&svm.support_vectors, svm.dim, svm.gamma);
        Ok(svm)
    }

    /// Checks the state (as after deserialisation): k ≥ 2, d ≥ 1, γ finite and
    /// positive, `sv_start` a non-decreasing k+1 partition of the support
    /// vectors, every array of the right length, every number finite.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        let k = self.n_classes;
        check_shape(self.dim, k)?;
        if !(self.gamma.is_finite() && self.gamma > 0.0) {
            return Err(invalid("gamma", self.gamma, "must be finite and > 0"));
        }
        check_len("sv_start", self.sv_start.len(), k + 1)?;
        let n_sv = self.support_indices.len();
        if self.sv_start[0] != 0
            || self.sv_start[k] != n_sv
            || self.sv_start.windows(2).any(|w| w[0] > w[1])
        {
            return Err(CheckError::Length {
                what: "sv_start (class partition of the support vectors)",
                got: self.sv_start[k],
                expected: n_sv,
            }
            .into());
        }
        check_len(
            "support_vectors",
            self.support_vectors.len(),
            n_sv * self.dim,
        )?;
        check_len("dual_coef", self.dual_coef.len(), (k - 1) * n_sv)?;
        let n_pairs = k * (k - 1) / 2;
        check_len("rho", self.rho.len(), n_pairs)?;
        check_len("sigmoids", self.sigmoids.len(), n_pairs)?;
        if !self.report.pairs.is_empty() {
            check_len("report pairs", self.report.pairs.len(), n_pairs)?;
        }
        check_finite("support_vectors", &self.support_vectors, self.dim)?;
        check_finite("dual_coef", &self.dual_coef, n_sv)?;
        check_finite("rho", &self.rho, 1)?;
        for (i, s) in self.sigmoids.iter().enumerate() {
            if !(s.a.is_finite() && s.b.is_finite()) {
                return Err(CheckError::NonFinite {
                    what: "sigmoids",
                    index: i,
                    width: 1,
                    value: if s.a.is_finite() { s.b } else { s.a },
                }
                .into());
            }
        }
        Ok(())
    }

    /// γ of the RBF kernel.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The coupling used by [`PosteriorClassifier::posterior`].
    pub fn coupling(&self) -> Coupling {
        self.coupling
    }

    /// Switches the coupling (the machines and sigmoids do not depend on it).
    pub fn set_coupling(&mut self, coupling: Coupling) {
        self.coupling = coupling;
    }

    /// Number of pairwise machines, k(k−1)/2.
    pub fn n_pairs(&self) -> usize {
        self.n_classes * (self.n_classes - 1) / 2
    }

    /// Support vectors, row-major `n_sv × d`, grouped by class.
    pub fn support_vectors(&self) -> &[f64] {
        &self.support_vectors
    }

    /// Training-row index of each support vector (scikit-learn's `support_`).
    pub fn support_indices(&self) -> &[u32] {
        &self.support_indices
    }

    /// Support vectors per class (scikit-learn's `n_support_`).
    pub fn support_counts(&self) -> Vec<usize> {
        self.sv_start.windows(2).map(|w| w[1] - w[0]).collect()
    }

    /// LIBSVM's `sv_coef` (scikit-learn's `dual_coef_` for k > 2), row-major
    /// `(k−1) × n_sv`: for a support vector of class c, row j−1 (j > c) holds its
    /// y·α in pair (c, j) and row j (j < c) its y·α in pair (j, c).
    pub fn dual_coef(&self) -> &[f64] {
        &self.dual_coef
    }

    /// ρ per pair: f_ij(x) = Σ y·α·K(sv, x) − ρ_ij (scikit-learn's `intercept_`
    /// is −ρ for k > 2).
    pub fn rho(&self) -> &[f64] {
        &self.rho
    }

    /// The Platt sigmoid per pair: r_ij = P(i | i or j, x) = 1/(1 + exp(A f_ij + B))
    /// (scikit-learn's `probA_`, `probB_`).
    pub fn sigmoids(&self) -> &[PlattSigmoid] {
        &self.sigmoids
    }

    /// Fit diagnostics (empty for a model deserialised without them).
    pub fn report(&self) -> &SvmFitReport {
        &self.report
    }

    /// The decision value of every pairwise machine for `x`, in pair order,
    /// into `dec` (length [`Svm::n_pairs`]); `scratch` as for
    /// [`PosteriorClassifier::posterior`]. Does not allocate.
    pub fn decision_values(
        &self,
        x: &[f64],
        scratch: &mut [f64],
        dec: &mut [f64],
    ) -> ClassifierResult<()> {
        check_len("decision values", dec.len(), self.n_pairs())?;
        check_row(self, x, scratch)?;
        let (_, dec_scratch, _) = self.kernels_and_decisions(x, scratch);
        dec.copy_from_slice(dec_scratch);
        Ok(())
    }

    /// Kernel values of `x` against every support vector, then the decision
    /// values; returns the kernel, decision and remaining parts of `scratch`
    /// (checked by the caller).
    fn kernels_and_decisions<'s>(
        &self,
        x: &[f64],
        scratch: &'s mut [f64],
    ) -> (&'s [f64], &'s mut [f64], &'s mut [f64]) {
        let (kv, rest) = scratch.split_at_mut(self.blocks.padded_len());
        self.blocks.kernels(x, kv);
        let (dec, rest) = rest.split_at_mut(self.n_pairs());
        self.decisions_from_kernels(kv, dec);
        (kv, dec, rest)
    }

    fn decisions_from_kernels(&self, kv: &[f64], dec: &mut [f64]) {
        let k = self.n_classes;
        let n_sv = self.support_indices.len();
        let s = &self.sv_start;
        let mut p = 0;
        for i in 0..k {
            for j in i + 1..k {
                let ci = &self.dual_coef[(j - 1) * n_sv..j * n_sv];
                let cj = &self.dual_coef[i * n_sv..(i + 1) * n_sv];
                dec[p] = dot(&ci[s[i]..s[i + 1]], &kv[s[i]..s[i + 1]])
                    + dot(&cj[s[j]..s[j + 1]], &kv[s[j]..s[j + 1]])
                    - self.rho[p];
                p += 1;
            }
        }
    }
}

impl PosteriorClassifier for Svm {
    fn n_classes(&self) -> usize {
        self.n_classes
    }

    fn dim(&self) -> usize {
        self.dim
    }

    /// Kernel values per support vector (rounded up to whole blocks), decision
    /// values per pair, the k×k pairwise probabilities and the coupling scratch.
    fn scratch_len(&self) -> usize {
        let k = self.n_classes;
        self.blocks.padded_len() + self.n_pairs() + k * k + coupling_scratch_len(k)
    }

    fn posterior(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) -> ClassifierResult<()> {
        check_input(self, x, scratch, out)?;
        let k = self.n_classes;
        let (_, dec, rest) = self.kernels_and_decisions(x, scratch);
        let (r, coupling_scratch) = rest.split_at_mut(k * k);
        let mut p = 0;
        for i in 0..k {
            r[i * k + i] = 0.0;
            for j in i + 1..k {
                let rij = self.sigmoids[p]
                    .probability(dec[p])
                    .clamp(MIN_PAIRWISE_PROB, 1.0 - MIN_PAIRWISE_PROB);
                r[i * k + j] = rij;
                r[j * k + i] = 1.0 - rij;
                p += 1;
            }
        }
        if k == 2 {
            // LIBSVM returns (r_01, r_10) directly.
            out[0] = r[1];
            out[1] = r[2];
            terrain_dsp::log_space::normalize(out);
            Ok(())
        } else {
            couple(self.coupling, r, k, coupling_scratch, out)
        }
    }
}
