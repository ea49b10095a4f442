//! Multi-layer perceptron (ALGORITHMS.md §2.2, dissertation §5.2.2): one hidden
//! layer of tanh units and softmax outputs,
//!
//! `h = tanh(W₁x + b₁)`, `a = softmax(W₂h + b₂)`, `p(c = j | x) = a_j`,
//!
//! trained by minimising the multiclass cross-entropy `E = −Σ_i ln a_{i,y_i}`
//! (E8; the code minimises E/n, which has the same minimiser and makes the
//! optimiser's tolerances independent of n) with quasi-Newton L-BFGS (`argmin`,
//! Moré–Thuente line search) on analytic gradients.
//!
//! **Early stopping (A14).** Before training, `K = round(0.1·n)` k-means clusters
//! are fitted to the training features with KKZ seeding
//! ([`terrain_math::KMeans`]); the training row nearest to each final centre
//! (ties to the lowest row index; a row nearest to two centres counts once) goes
//! to the validation set and the others are trained on. After every L-BFGS
//! iteration an observer evaluates the validation cross-entropy (mean over the
//! validation rows) and keeps the weights with the smallest one seen, the
//! initial weights included; the model is those weights. Training stops at
//! `max_iter`, at L-BFGS convergence, or after `patience` iterations without a
//! new validation minimum. Netlab's early stopping (which the thesis follows)
//! monitors the same error function on the validation set; the
//! misclassification rate would be flat over long stretches.
//!
//! **Initialisation (A15).** Every weight and bias of a layer is drawn from
//! N(0, 1/fan_in) (fan_in = d for the hidden layer, n_hidden for the output
//! layer) from `ChaCha8Rng::seed_from_u64(seed)` with Box–Muller, so a seed fixes
//! the model bit for bit (the gradient sums partial sums of fixed 256-row chunks
//! in chunk order, independent of the thread count).
//!
//! **Parameter layout** (one `Vec<f64>`): `W₁` (n_hidden × d, row-major), `b₁`
//! (n_hidden), `W₂` (k × n_hidden, row-major), `b₂` (k).

use std::cell::RefCell;
use std::sync::{Arc, Mutex};

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{CostFunction, Error as ArgminError, Executor, Gradient, IterState, KV, State};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use terrain_dsp::log_space::log_sum_exp;
use terrain_math::{KMeans, KMeansInit, KMeansParams};

use crate::classifier::{
    ClassifierResult, Fit, PosteriorClassifier, TrainingSet, check_input, check_labels,
    check_shape, posterior_from_log_scores,
};
use terrain_math::CheckError;

use crate::error::{ClassifierError, check_len, invalid};

/// Rows per parallel chunk of the loss and gradient (fixed, for determinism).
const CHUNK_ROWS: usize = 256;

/// Hyper-parameters of the MLP.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MlpParams {
    /// Hidden tanh units (default 16; the §5.4.1 grid is {8, 12, 16, 20, 24}, see
    /// [`MlpParams::grid`]). At least 1.
    pub n_hidden: usize,
    /// Maximum L-BFGS iterations (default 300). At least 1.
    pub max_iter: usize,
    /// Stop after this many iterations without a new validation minimum
    /// (default `Some(50)`); `None` runs to `max_iter` or convergence. The kept
    /// weights are the same either way unless the validation error would have
    /// reached a new minimum later. At least 1 if set.
    pub patience: Option<usize>,
    /// Fraction of the training rows used for validation, K = round(f·n) k-means
    /// clusters (default 0.1, A14). In [0, 0.5]. If K = 0 (f = 0 or n < 5 at the
    /// default) there is no early stopping and the final iterate is kept.
    pub validation_fraction: f64,
    /// L-BFGS memory, the number of correction pairs (default 10). At least 1.
    pub lbfgs_memory: usize,
}

impl Default for MlpParams {
    fn default() -> Self {
        MlpParams {
            n_hidden: 16,
            max_iter: 300,
            patience: Some(50),
            validation_fraction: 0.1,
            lbfgs_memory: 10,
        }
    }
}

impl MlpParams {
    /// The §5.4.1 grid: n_hidden ∈ {8, 12, 16, 20, 24}, other fields default.
    pub fn grid() -> Vec<MlpParams> {
        [8, 12, 16, 20, 24]
            .into_iter()
            .map(|n_hidden| MlpParams {
                n_hidden,
                ..MlpParams::default()
            })
            .collect()
    }

    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        if self.n_hidden == 0 {
            return Err(invalid("n_hidden", 0, "at least 1 hidden unit"));
        }
        if self.max_iter == 0 {
            return Err(invalid("max_iter", 0, "at least 1 iteration"));
        }
        if self.patience == Some(0) {
            return Err(invalid("patience", 0, "at least 1 iteration if set"));
        }
        if !(self.validation_fraction.is_finite()
            && (0.0..=0.5).contains(&self.validation_fraction))
        {
            return Err(invalid(
                "validation_fraction",
                self.validation_fraction,
                "must be in [0, 0.5]",
            ));
        }
        if self.lbfgs_memory == 0 {
            return Err(invalid("lbfgs_memory", 0, "at least 1 correction pair"));
        }
        Ok(())
    }
}

/// How training went (kept in the model for reports).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpTraining {
    /// Validation rows (indices into the training set), ascending; empty without
    /// early stopping.
    pub validation_rows: Vec<usize>,
    /// L-BFGS iterations run.
    pub iterations: usize,
    /// Iteration whose weights were kept (0 = the initial weights).
    pub best_iteration: usize,
    /// Mean validation cross-entropy of the kept weights (`None` without a
    /// validation set).
    pub validation_loss: Option<f64>,
    /// Mean training cross-entropy of the kept weights (`None` if untrained).
    pub training_loss: Option<f64>,
    /// Why training stopped, in words (`"patience"`, argmin's termination
    /// reason, or a line-search failure after progress).
    pub stopped_by: String,
}

/// A fitted MLP. Serialisable; [`MlpClassifier::validate`] checks a
/// deserialised one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpClassifier {
    /// Input dimension d.
    pub dim: usize,
    /// Number of classes k.
    pub n_classes: usize,
    /// Hidden units.
    pub n_hidden: usize,
    /// All weights in the layout of the module docs,
    /// `n_hidden·(d + 1) + k·(n_hidden + 1)` values.
    pub weights: Vec<f64>,
    /// The training record.
    pub training: MlpTraining,
}

/// Shapes of the network.
#[derive(Debug, Clone, Copy)]
struct Shape {
    d: usize,
    h: usize,
    k: usize,
}

impl Shape {
    fn n_weights(self) -> usize {
        self.h * (self.d + 1) + self.k * (self.h + 1)
    }

    /// `(W₁, b₁, W₂, b₂)` of a parameter vector of length [`Shape::n_weights`].
    fn split(self, w: &[f64]) -> (&[f64], &[f64], &[f64], &[f64]) {
        let (w1, rest) = w.split_at(self.h * self.d);
        let (b1, rest) = rest.split_at(self.h);
        let (w2, b2) = rest.split_at(self.k * self.h);
        (w1, b1, w2, b2)
    }

    /// Forward pass of one row: hidden activations into `hidden` (length h),
    /// output scores `z` (pre-softmax) into `out` (length k).
    #[inline]
    fn forward(self, w: &[f64], x: &[f64], hidden: &mut [f64], out: &mut [f64]) {
        let (w1, b1, w2, b2) = self.split(w);
        for ((hj, row), b) in hidden.iter_mut().zip(w1.chunks_exact(self.d)).zip(b1) {
            let s: f64 = row.iter().zip(x).map(|(a, b)| a * b).sum();
            *hj = (s + b).tanh();
        }
        for ((o, row), b) in out.iter_mut().zip(w2.chunks_exact(self.h)).zip(b2) {
            let s: f64 = row.iter().zip(hidden.iter()).map(|(a, b)| a * b).sum();
            *o = s + b;
        }
    }

    /// `Σ_i (LSE(z_i) − z_{i,y_i})` and its gradient (added into `grad`) over
    /// the given rows.
    fn loss_grad_rows(self, w: &[f64], x: &[f64], y: &[u32], mut grad: Option<&mut [f64]>) -> f64 {
        let mut hidden = vec![0.0; self.h];
        let mut z = vec![0.0; self.k];
        let mut dh = vec![0.0; self.h];
        let (_, _, w2, _) = self.split(w);
        let mut loss = 0.0;
        for (xi, &yi) in x.chunks_exact(self.d).zip(y) {
            self.forward(w, xi, &mut hidden, &mut z);
            let yi = yi as usize;
            let lse = log_sum_exp(&z);
            loss += lse - z[yi];
            let Some(g) = grad.as_deref_mut() else {
                continue;
            };
            // δ₂ = a − e_y, stored in z.
            for (c, zc) in z.iter_mut().enumerate() {
                *zc = (*zc - lse).exp() - if c == yi { 1.0 } else { 0.0 };
            }
            let (g1, rest) = g.split_at_mut(self.h * self.d);
            let (gb1, rest) = rest.split_at_mut(self.h);
            let (g2, gb2) = rest.split_at_mut(self.k * self.h);
            dh.fill(0.0);
            for (c, &dc) in z.iter().enumerate() {
                gb2[c] += dc;
                let row = &mut g2[c * self.h..(c + 1) * self.h];
                let wrow = &w2[c * self.h..(c + 1) * self.h];
                for j in 0..self.h {
                    row[j] += dc * hidden[j];
                    dh[j] += dc * wrow[j];
                }
            }
            for j in 0..self.h {
                let dj = dh[j] * (1.0 - hidden[j] * hidden[j]);
                gb1[j] += dj;
                for (gv, xv) in g1[j * self.d..(j + 1) * self.d].iter_mut().zip(xi) {
                    *gv += dj * xv;
                }
            }
        }
        loss
    }

    /// Mean loss and (optionally) its gradient over a row-major set, in
    /// parallel over fixed chunks summed in chunk order.
    fn mean_loss_grad(self, w: &[f64], x: &[f64], y: &[u32], want_grad: bool) -> (f64, Vec<f64>) {
        let n = y.len();
        let p = if want_grad { self.n_weights() } else { 0 };
        let parts: Vec<(f64, Vec<f64>)> = x
            .par_chunks(CHUNK_ROWS * self.d)
            .zip(y.par_chunks(CHUNK_ROWS))
            .map(|(xc, yc)| {
                let mut g = vec![0.0; p];
                let l = self.loss_grad_rows(w, xc, yc, want_grad.then_some(&mut g[..]));
                (l, g)
            })
            .collect();
        let mut loss = 0.0;
        let mut grad = vec![0.0; p];
        for (l, g) in parts {
            loss += l;
            grad.iter_mut().zip(&g).for_each(|(a, b)| *a += b);
        }
        let inv = 1.0 / n.max(1) as f64;
        grad.iter_mut().for_each(|g| *g *= inv);
        (loss * inv, grad)
    }
}

/// A parameter vector with its loss and gradient.
type Evaluated = (Vec<f64>, f64, Vec<f64>);

/// The training objective for argmin: mean cross-entropy over the training
/// rows. Cost and gradient come from one pass; the last pair is cached, since
/// the line search asks for both at the same point.
struct Objective<'a> {
    shape: Shape,
    x: &'a [f64],
    y: &'a [u32],
    cache: RefCell<Option<Evaluated>>,
}

impl Objective<'_> {
    fn eval(&self, w: &[f64]) -> Result<(f64, Vec<f64>), ArgminError> {
        if let Ok(c) = self.cache.try_borrow()
            && let Some((cw, l, g)) = c.as_ref()
            && cw.as_slice() == w
        {
            return Ok((*l, g.clone()));
        }
        let (l, g) = self.shape.mean_loss_grad(w, self.x, self.y, true);
        if !l.is_finite() || g.iter().any(|v| !v.is_finite()) {
            return Err(ArgminError::msg(format!(
                "non-finite training loss {l} or gradient"
            )));
        }
        if let Ok(mut c) = self.cache.try_borrow_mut() {
            *c = Some((w.to_vec(), l, g.clone()));
        }
        Ok((l, g))
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, w: &Vec<f64>) -> Result<f64, ArgminError> {
        Ok(self.eval(w)?.0)
    }
}

impl Gradient for Objective<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;

    fn gradient(&self, w: &Vec<f64>) -> Result<Vec<f64>, ArgminError> {
        Ok(self.eval(w)?.1)
    }
}

/// What the early-stopping observer shares with `fit`.
#[derive(Debug, Default, Clone)]
struct Watch {
    best: Option<(f64, usize, Vec<f64>)>,
    iterations: usize,
    patience_hit: bool,
}

/// Evaluates the validation loss after every iteration and keeps the best
/// weights; signals patience exhaustion by returning an error, which `fit`
/// recognises through `Watch::patience_hit`.
struct EarlyStopping {
    shape: Shape,
    x: Vec<f64>,
    y: Vec<u32>,
    patience: Option<usize>,
    watch: Arc<Mutex<Watch>>,
}

type LbfgsState = IterState<Vec<f64>, Vec<f64>, (), (), (), f64>;

impl EarlyStopping {
    fn see(&self, state: &LbfgsState, iteration: usize) -> Result<(), ArgminError> {
        let Some(w) = state.get_param() else {
            return Ok(());
        };
        let (loss, _) = self.shape.mean_loss_grad(w, &self.x, &self.y, false);
        let mut watch = self
            .watch
            .lock()
            .map_err(|_| ArgminError::msg("early-stopping state poisoned"))?;
        watch.iterations = iteration;
        let improved = match &watch.best {
            None => loss.is_finite(),
            Some((b, _, _)) => loss < *b,
        };
        if improved {
            watch.best = Some((loss, iteration, w.clone()));
        } else if let (Some(p), Some((_, at, _))) = (self.patience, &watch.best)
            && iteration - at >= p
        {
            watch.patience_hit = true;
            return Err(ArgminError::msg("patience exhausted"));
        }
        Ok(())
    }
}

impl Observe<LbfgsState> for EarlyStopping {
    fn observe_init(
        &mut self,
        _name: &str,
        state: &LbfgsState,
        _kv: &KV,
    ) -> Result<(), ArgminError> {
        self.see(state, 0)
    }

    fn observe_iter(&mut self, state: &LbfgsState, _kv: &KV) -> Result<(), ArgminError> {
        // Called before the executor increments the counter: this is iteration
        // `get_iter() + 1`.
        self.see(state, state.get_iter() as usize + 1)
    }
}

/// A standard normal from two uniforms (Box–Muller, cosine branch).
fn std_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Seeded N(0, 1/fan_in) weights (A15).
fn init_weights(shape: Shape, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut w = Vec::with_capacity(shape.n_weights());
    let s1 = 1.0 / (shape.d as f64).sqrt();
    for _ in 0..shape.h * (shape.d + 1) {
        w.push(s1 * std_normal(&mut rng));
    }
    let s2 = 1.0 / (shape.h as f64).sqrt();
    for _ in 0..shape.k * (shape.h + 1) {
        w.push(s2 * std_normal(&mut rng));
    }
    w
}

/// The A14 validation rows: the row nearest to each final centre of KKZ-seeded
/// k-means with `K = round(fraction·n)` clusters, ascending, without
/// duplicates. Empty if K = 0.
pub fn validation_rows(x: &[f64], d: usize, fraction: f64) -> Result<Vec<usize>, ClassifierError> {
    let n = x.len().checked_div(d).unwrap_or(0);
    let k = (fraction * n as f64).round() as usize;
    if k == 0 {
        return Ok(Vec::new());
    }
    let km = KMeans::fit(x, d, &KMeansParams::new(k).with_init(KMeansInit::Kkz)).map_err(|e| {
        ClassifierError::Numerical {
            what: "MLP validation split (k-means, A14)",
            detail: format!("K = {k} on {n} rows: {e}"),
        }
    })?;
    let mut rows = Vec::with_capacity(k);
    for c in km.centres.chunks_exact(d) {
        let mut best = (f64::INFINITY, 0);
        for (i, r) in x.chunks_exact(d).enumerate() {
            let mut s = 0.0;
            for (a, b) in r.iter().zip(c) {
                let t = a - b;
                s += t * t;
            }
            if s < best.0 {
                best = (s, i);
            }
        }
        rows.push(best.1);
    }
    rows.sort_unstable();
    rows.dedup();
    Ok(rows)
}

impl MlpClassifier {
    fn shape(&self) -> Shape {
        Shape {
            d: self.dim,
            h: self.n_hidden,
            k: self.n_classes,
        }
    }

    /// Checks a deserialised model: d, n_hidden ≥ 1, k ≥ 2, the weight count,
    /// finite weights.
    pub fn validate(&self) -> Result<(), ClassifierError> {
        check_shape(self.dim, self.n_classes)?;
        if self.n_hidden == 0 {
            return Err(invalid("n_hidden", 0, "at least 1 hidden unit"));
        }
        check_len("MLP weights", self.weights.len(), self.shape().n_weights())?;
        if let Some((i, v)) = self
            .weights
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(CheckError::NonFinite {
                what: "MLP weights",
                index: i,
                width: 1,
                value: *v,
            }
            .into());
        }
        Ok(())
    }

    /// Mean cross-entropy `−(1/n) Σ ln a_{i,y_i}` of these weights on a row-major
    /// set and its gradient with respect to [`MlpClassifier::weights`] (for
    /// tests and diagnostics).
    pub fn loss_and_gradient(
        &self,
        x: &[f64],
        y: &[u32],
    ) -> Result<(f64, Vec<f64>), ClassifierError> {
        self.validate()?;
        check_len("feature matrix", x.len(), y.len() * self.dim)?;
        check_labels(y, self.n_classes)?;
        Ok(self.shape().mean_loss_grad(&self.weights, x, y, true))
    }

    /// An untrained network with the seeded initial weights of [`Fit::fit`].
    pub fn initial(
        dim: usize,
        n_classes: usize,
        params: &MlpParams,
        seed: u64,
    ) -> Result<Self, ClassifierError> {
        params.validate()?;
        let shape = Shape {
            d: dim,
            h: params.n_hidden,
            k: n_classes,
        };
        let m = MlpClassifier {
            dim,
            n_classes,
            n_hidden: params.n_hidden,
            weights: init_weights(shape, seed),
            training: MlpTraining {
                validation_rows: Vec::new(),
                iterations: 0,
                best_iteration: 0,
                validation_loss: None,
                training_loss: None,
                stopped_by: "not trained".into(),
            },
        };
        m.validate()?;
        Ok(m)
    }
}

impl Fit for MlpClassifier {
    type Params = MlpParams;

    fn fit(data: &TrainingSet<'_>, params: &MlpParams, seed: u64) -> ClassifierResult<Self> {
        params.validate()?;
        let (d, k) = (data.dim(), data.n_classes());
        let mut model = MlpClassifier::initial(d, k, params, seed)?;
        let shape = model.shape();
        let validation = validation_rows(data.x(), d, params.validation_fraction)?;
        let (mut tx, mut ty, mut vx, mut vy) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut next_val = validation.iter().peekable();
        for (i, &label) in data.y().iter().enumerate() {
            if next_val.peek() == Some(&&i) {
                next_val.next();
                vx.extend_from_slice(data.row(i));
                vy.push(label);
            } else {
                tx.extend_from_slice(data.row(i));
                ty.push(label);
            }
        }
        let objective = Objective {
            shape,
            x: &tx,
            y: &ty,
            cache: RefCell::new(None),
        };
        let watch = Arc::new(Mutex::new(Watch::default()));
        let solver = LBFGS::new(MoreThuenteLineSearch::new(), params.lbfgs_memory);
        let init = model.weights.clone();
        let mut exec = Executor::new(objective, solver)
            .configure(|s| s.param(init).max_iters(params.max_iter as u64))
            .ctrlc(false);
        if !vy.is_empty() {
            exec = exec.add_observer(
                EarlyStopping {
                    shape,
                    x: vx,
                    y: vy,
                    patience: params.patience,
                    watch: Arc::clone(&watch),
                },
                ObserverMode::Always,
            );
        }
        let result = exec.run();
        let watch = watch
            .lock()
            .map_err(|_| ClassifierError::Numerical {
                what: "MLP training",
                detail: "early-stopping state poisoned".into(),
            })?
            .clone();
        let (weights, iterations, stopped_by) = match result {
            Ok(r) => {
                let iters = r.state.get_iter() as usize;
                let reason = r
                    .state
                    .get_termination_reason()
                    .map_or_else(|| "unknown".to_string(), |t| t.text().to_string());
                let final_w = r.state.get_best_param().cloned();
                match (&watch.best, final_w) {
                    (Some((_, _, w)), _) => (w.clone(), iters, reason),
                    (None, Some(w)) => (w, iters, reason),
                    (None, None) => (model.weights.clone(), iters, reason),
                }
            }
            Err(e) => match &watch.best {
                Some((_, _, w)) if watch.patience_hit => {
                    (w.clone(), watch.iterations, "patience".to_string())
                }
                Some((_, at, w)) if watch.iterations > 0 || *at > 0 => (
                    w.clone(),
                    watch.iterations,
                    format!("line search failed after progress: {e}"),
                ),
                _ => {
                    return Err(ClassifierError::Numerical {
                        what: "MLP training (L-BFGS)",
                        detail: format!("{e}"),
                    });
                }
            },
        };
        let (training_loss, _) = shape.mean_loss_grad(&weights, &tx, &ty, false);
        model.weights = weights;
        model.training = MlpTraining {
            validation_rows: validation,
            iterations,
            best_iteration: watch.best.as_ref().map_or(iterations, |b| b.1),
            validation_loss: watch.best.as_ref().map(|b| b.0),
            training_loss: Some(training_loss),
            stopped_by,
        };
        model.validate()?;
        Ok(model)
    }
}

impl PosteriorClassifier for MlpClassifier {
    fn n_classes(&self) -> usize {
        self.n_classes
    }

    fn dim(&self) -> usize {
        self.dim
    }

    /// The hidden activations.
    fn scratch_len(&self) -> usize {
        self.n_hidden
    }

    fn posterior(&self, x: &[f64], scratch: &mut [f64], out: &mut [f64]) -> ClassifierResult<()> {
        check_input(self, x, scratch, out)?;
        self.shape()
            .forward(&self.weights, x, &mut scratch[..self.n_hidden], out);
        posterior_from_log_scores(out, "MLP posterior")
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use super::*;

    /// Three well-separated Gaussian blobs in 4-D.
    fn blobs(n_per: usize, seed: u64) -> (Vec<f64>, Vec<u32>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let centres = [
            [3.0, 0.0, 0.0, 1.0],
            [-3.0, 1.0, 0.0, 0.0],
            [0.0, -1.0, 3.0, -1.0],
        ];
        let (mut x, mut y) = (Vec::new(), Vec::new());
        for i in 0..3 * n_per {
            let c = i % 3;
            for v in centres[c] {
                x.push(v + 0.5 * std_normal(&mut rng));
            }
            y.push(c as u32);
        }
        (x, y)
    }

    #[test]
    fn params_are_validated() {
        assert!(MlpParams::default().validate().is_ok());
        assert_eq!(MlpParams::grid().len(), 5);
        let d = MlpParams::default();
        let cases: [(MlpParams, &str); 7] = [
            (MlpParams { n_hidden: 0, ..d }, "n_hidden"),
            (MlpParams { max_iter: 0, ..d }, "max_iter"),
            (
                MlpParams {
                    patience: Some(0),
                    ..d
                },
                "patience",
            ),
            (
                MlpParams {
                    validation_fraction: -0.1,
                    ..d
                },
                "validation_fraction",
            ),
            (
                MlpParams {
                    validation_fraction: 0.6,
                    ..d
                },
                "validation_fraction",
            ),
            (
                MlpParams {
                    validation_fraction: f64::NAN,
                    ..d
                },
                "validation_fraction",
            ),
            (
                MlpParams {
                    lbfgs_memory: 0,
                    ..d
                },
                "lbfgs_memory",
            ),
        ];
        for (p, name) in cases {
            match p.validate() {
                Err(ClassifierError::Check(CheckError::InvalidParam { field, .. })) => {
                    assert_eq!(field, name)
                }
                other => panic!("{name}: {other:?}"),
            }
        }
        assert!(
            MlpParams {
                patience: None,
                validation_fraction: 0.0,
                ..d
            }
            .validate()
            .is_ok()
        );
    }

    #[test]
    fn gradient_matches_finite_differences() {
        let (x, y) = blobs(10, 1);
        let params = MlpParams {
            n_hidden: 5,
            ..MlpParams::default()
        };
        let m = MlpClassifier::initial(4, 3, &params, 9).unwrap();
        let (_, g) = m.loss_and_gradient(&x, &y).unwrap();
        let h = 1e-6;
        for (i, gi) in g.iter().enumerate() {
            let mut p = m.clone();
            p.weights[i] += h;
            let (lp, _) = p.loss_and_gradient(&x, &y).unwrap();
            p.weights[i] -= 2.0 * h;
            let (lm, _) = p.loss_and_gradient(&x, &y).unwrap();
            let fd = (lp - lm) / (2.0 * h);
            // Central differences: O(h²) truncation plus O(ε/h) rounding.
            assert!(
                (fd - gi).abs() <= 1e-7 * (1.0 + gi.abs()),
                "w[{i}]: {fd} vs {gi}"
            );
        }
    }

    #[test]
    fn validation_rows_follow_a14() {
        let (x, _) = blobs(20, 2);
        let v = validation_rows(&x, 4, 0.1).unwrap();
        assert!(!v.is_empty() && v.len() <= 6);
        assert!(v.windows(2).all(|w| w[0] < w[1]));
        assert!(validation_rows(&x, 4, 0.0).unwrap().is_empty());
    }

    #[test]
    fn posterior_checks_and_serde() {
        let m = MlpClassifier::initial(4, 3, &MlpParams::default(), 0).unwrap();
        let mut s = vec![0.0; m.scratch_len()];
        let mut p = [0.0; 3];
        m.posterior(&[0.1, 0.2, 0.3, 0.4], &mut s, &mut p).unwrap();
        assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-15);
        assert!(
            m.posterior(&[0.1, 0.2, f64::NAN, 0.4], &mut s, &mut p)
                .is_err()
        );
        assert!(m.posterior(&[0.1, 0.2, 0.3], &mut s, &mut p).is_err());
        let json = serde_json::to_string(&m).unwrap();
        let back: MlpClassifier = serde_json::from_str(&json).unwrap();
        back.validate().unwrap();
        assert_eq!(back.weights, m.weights);
        let mut bad = m.clone();
        bad.weights.pop();
        assert!(bad.validate().is_err());
        let mut bad = m.clone();
        bad.weights[3] = f64::INFINITY;
        assert!(bad.validate().is_err());
        let mut bad = m;
        bad.n_classes = 1;
        assert!(bad.validate().is_err());
    }
}
