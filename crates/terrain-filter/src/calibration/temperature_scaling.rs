//! [`TemperatureScaling`]: one temperature T > 0 for every class (Guo et al.
//! 2017, §4.2, applied to log-posteriors instead of logits):
//!
//! ```text
//! p̃_i ∝ exp(ln max(p_i, ε) / T) = max(p_i, ε)^{1/T}
//! ```
//!
//! T > 1 softens an over-confident classifier (single windows near 1.0, the
//! SVM and MLP of issue #13), T < 1 sharpens an under-confident one, T = 1 is
//! the identity (and is applied as an exact copy). The argmax never moves,
//! so the single-observation class and its TPR are unchanged; what changes
//! is how much one window can move the Bayes filter. The floor ε keeps a
//! hard zero (trees, kNN) a finite log, and fitting and applying use the
//! same floor, so the map fitted is the map applied. ε is the map's second
//! parameter: with ε = 1e-300 ([`PROB_FLOOR`]) one held-out window whose
//! true class a forest gave 0 costs 690 nats, and the NLL is minimised by
//! flattening every posterior (T → ∞; measured on BorealTC: the forest's
//! T ran into the bracket's end at 100 and its held-out ECE rose from 0.08
//! to 0.37), so ε is chosen with T from a short grid
//! ([`DEFAULT_FLOORS`]: 1e-300, 1e-6, 1e-4, 1e-3, 1e-2), the pair with the
//! lowest NLL winning (ties to the smaller ε). A model file without a floor
//! means 1e-300.
//!
//! **Fit** ([`TemperatureScaling::fit`]): for each floor ε of the grid, T minimises the mean negative
//! log-likelihood of the labels under the scaled posteriors,
//! `NLL(T) = −(1/n) Σ_t ln p̃_t(y_t)`. With β = 1/T and l = ln max(p, ε),
//! `NLL = (1/n) Σ_t [−β l_{t,y} + ln Σ_i exp(β l_{t,i})]` is convex in β
//! (a log-sum-exp of linear functions of β), hence unimodal in u = ln T
//! (u ↦ β = e^{−u} is monotone). It is minimised over u by golden-section
//! search in the bracket [ln T_min, ln T_max] of [`TemperatureFitParams`]:
//! robust (no derivatives, no step size, cannot diverge), and 1-D, so
//! ≈ 45 evaluations of O(n·k) reach the tolerance 1e-6 on ln T. A
//! minimum at an end of the bracket is reported
//! ([`TemperatureFit::at_bound`]). The posteriors must be out-of-fold
//! (grouped by run): a classifier's posteriors of its own training windows
//! are more confident than those of a new drive.
//!
//! [`TemperatureScaling::apply`] writes into a caller's buffer and does not
//! allocate (the engine's per-window path, through
//! [`FilterStage::step`](crate::FilterStage::step)).

use serde::{Deserialize, Serialize};
use terrain_dsp::log_space::{PROB_FLOOR, log_normalize, log_sum_exp};

use super::CalibrationError;

/// Default T_min of the fit's bracket: 0.05 (a twenty-fold sharpening).
pub const DEFAULT_MIN_TEMPERATURE: f64 = 0.05;
/// Default T_max of the fit's bracket: 100 (posteriors of 1 − 1e-6 against
/// 1e-6 become about 0.53 : 0.47 for two classes).
pub const DEFAULT_MAX_TEMPERATURE: f64 = 100.0;
/// Default tolerance of the golden-section search on ln T.
pub const DEFAULT_LOG_TEMPERATURE_TOLERANCE: f64 = 1e-6;
/// Default floors ε the fit chooses from, ascending (module docs).
pub const DEFAULT_FLOORS: [f64; 5] = [PROB_FLOOR, 1e-6, 1e-4, 1e-3, 1e-2];

fn default_floor() -> f64 {
    PROB_FLOOR
}

/// A temperature map of posteriors (module docs). The default is the
/// identity, T = 1 (what a model file without a `calibration` field means).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemperatureScaling {
    /// T > 0, finite.
    pub temperature: f64,
    /// ε in (0, 0.1]: entries below it count as ε (absent in files written
    /// before it existed: 1e-300).
    #[serde(default = "default_floor")]
    pub floor: f64,
}

impl Default for TemperatureScaling {
    fn default() -> Self {
        TemperatureScaling::IDENTITY
    }
}

impl TemperatureScaling {
    /// T = 1.
    pub const IDENTITY: TemperatureScaling = TemperatureScaling {
        temperature: 1.0,
        floor: PROB_FLOOR,
    };

    /// A checked temperature, floor 1e-300.
    ///
    /// # Errors
    ///
    /// [`CalibrationError::InvalidParameter`] naming `temperature` if it is
    /// not finite and > 0.
    pub fn new(temperature: f64) -> Result<Self, CalibrationError> {
        Self::with_floor(temperature, PROB_FLOOR)
    }

    /// A checked temperature and floor.
    ///
    /// # Errors
    ///
    /// [`CalibrationError::InvalidParameter`] naming `temperature` (not
    /// finite and > 0) or `floor` (not in (0, 0.1]).
    pub fn with_floor(temperature: f64, floor: f64) -> Result<Self, CalibrationError> {
        let t = TemperatureScaling { temperature, floor };
        t.validate()?;
        Ok(t)
    }

    /// Checks the temperature (for one read from a model file).
    ///
    /// # Errors
    ///
    /// As [`TemperatureScaling::new`].
    pub fn validate(&self) -> Result<(), CalibrationError> {
        if !(self.temperature.is_finite() && self.temperature > 0.0) {
            return Err(CalibrationError::invalid(
                "temperature",
                self.temperature,
                "must be finite and > 0",
            ));
        }
        check_floor("floor", self.floor)
    }

    /// Whether this is the identity (T = 1 exactly; the floor is then not
    /// applied either).
    pub fn is_identity(&self) -> bool {
        self.temperature == 1.0
    }

    /// Writes the scaled `posterior` to `out` (same length); no allocation.
    /// The result sums to 1 within a few ulp (log-space normalisation).
    ///
    /// # Panics
    ///
    /// If `out` and `posterior` differ in length (a caller bug).
    #[inline]
    pub fn apply(&self, posterior: &[f64], out: &mut [f64]) {
        assert_eq!(
            posterior.len(),
            out.len(),
            "posterior and out must have the same length"
        );
        if self.is_identity() {
            out.copy_from_slice(posterior);
            return;
        }
        let beta = 1.0 / self.temperature;
        for (o, &p) in out.iter_mut().zip(posterior) {
            *o = p.max(self.floor).ln() * beta;
        }
        log_normalize(out);
    }

    /// [`apply`](Self::apply) to every row of a row-major matrix with
    /// `n_classes` columns.
    ///
    /// # Errors
    ///
    /// [`CalibrationError::Shape`] if the length is not a multiple of
    /// `n_classes` (or `n_classes` is 0).
    pub fn apply_rows(
        &self,
        posteriors: &[f64],
        n_classes: usize,
    ) -> Result<Vec<f64>, CalibrationError> {
        check_shape(posteriors, n_classes, None)?;
        let mut out = vec![0.0; posteriors.len()];
        for (o, p) in out
            .chunks_exact_mut(n_classes)
            .zip(posteriors.chunks_exact(n_classes))
        {
            self.apply(p, o);
        }
        Ok(out)
    }

    /// Fits T on `posteriors` (row-major, `labels.len() × n_classes`,
    /// out-of-fold) and their labels, by golden-section search on ln T
    /// (module docs).
    ///
    /// # Errors
    ///
    /// [`CalibrationError::InvalidParameter`] for bad `params`;
    /// [`CalibrationError::Shape`] for a matrix that is not
    /// `labels.len() × n_classes` or is empty; [`CalibrationError::BadRow`]
    /// for a row with a non-finite or negative entry, or a label not below
    /// `n_classes`.
    pub fn fit(
        posteriors: &[f64],
        n_classes: usize,
        labels: &[u32],
        params: &TemperatureFitParams,
    ) -> Result<TemperatureFit, CalibrationError> {
        params.validate()?;
        check_shape(posteriors, n_classes, Some(labels.len()))?;
        for (row, (p, &label)) in posteriors.chunks_exact(n_classes).zip(labels).enumerate() {
            if label as usize >= n_classes {
                return Err(CalibrationError::BadRow {
                    row,
                    detail: format!("label {label} is not below {n_classes} classes"),
                });
            }
            if let Some(v) = p.iter().find(|v| !v.is_finite() || **v < 0.0) {
                return Err(CalibrationError::BadRow {
                    row,
                    detail: format!("entry {v} is not finite and ≥ 0"),
                });
            }
        }
        let mut scratch = vec![0.0; n_classes];
        let raw: Vec<f64> = posteriors.iter().map(|p| p.max(PROB_FLOOR).ln()).collect();
        let nll_before = mean_nll(&raw, n_classes, labels, 1.0, &mut scratch);
        let mut best: Option<(f64, f64, f64, bool)> = None;
        let mut evaluations = 1;
        for &floor in &params.floors {
            // Log-posteriors once per floor; the search only rescales them.
            let logs: Vec<f64> = posteriors.iter().map(|p| p.max(floor).ln()).collect();
            let (log_t, nll, n, at_bound) =
                golden_section(&logs, n_classes, labels, params, &mut scratch);
            evaluations += n;
            if best.is_none_or(|b| nll < b.2) {
                best = Some((log_t.exp(), floor, nll, at_bound));
            }
        }
        let (temperature, floor, nll_after, at_bound) =
            best.unwrap_or((1.0, PROB_FLOOR, nll_before, false));
        Ok(TemperatureFit {
            scaling: TemperatureScaling { temperature, floor },
            nll_before,
            nll_after,
            evaluations,
            at_bound,
            windows: labels.len(),
        })
    }
}

/// Golden-section search of ln T on the log-posteriors `logs`: (ln T, its
/// NLL, evaluations, whether it lies at an end of the bracket).
fn golden_section(
    logs: &[f64],
    k: usize,
    labels: &[u32],
    params: &TemperatureFitParams,
    scratch: &mut [f64],
) -> (f64, f64, usize, bool) {
    let mut nll = |log_t: f64| mean_nll(logs, k, labels, (-log_t).exp(), scratch);
    // The interior points keep the ratio 1/φ.
    let inv_phi = (5f64.sqrt() - 1.0) / 2.0;
    let (lo, hi) = (params.min_temperature.ln(), params.max_temperature.ln());
    let (mut a, mut b) = (lo, hi);
    let mut c = b - inv_phi * (b - a);
    let mut d = a + inv_phi * (b - a);
    let (mut fc, mut fd) = (nll(c), nll(d));
    let mut evaluations = 2;
    while b - a > params.log_temperature_tolerance {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - inv_phi * (b - a);
            fc = nll(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + inv_phi * (b - a);
            fd = nll(d);
        }
        evaluations += 1;
    }
    let log_t = 0.5 * (a + b);
    let at_bound = log_t - lo < 2.0 * params.log_temperature_tolerance
        || hi - log_t < 2.0 * params.log_temperature_tolerance;
    (log_t, nll(log_t), evaluations + 1, at_bound)
}

/// `−(1/n) Σ_t ln softmax(β·l_t)_{y_t}` for log-posterior rows `logs`.
fn mean_nll(logs: &[f64], k: usize, labels: &[u32], beta: f64, scratch: &mut [f64]) -> f64 {
    let mut sum = 0.0;
    for (l, &y) in logs.chunks_exact(k).zip(labels) {
        for (s, &v) in scratch.iter_mut().zip(l) {
            *s = beta * v;
        }
        sum += log_sum_exp(scratch) - scratch[y as usize];
    }
    sum / labels.len() as f64
}

fn check_shape(
    posteriors: &[f64],
    n_classes: usize,
    rows: Option<usize>,
) -> Result<(), CalibrationError> {
    let ok = n_classes > 0
        && posteriors.len().is_multiple_of(n_classes)
        && rows.is_none_or(|n| n > 0 && posteriors.len() == n * n_classes);
    if ok {
        Ok(())
    } else {
        Err(CalibrationError::Shape {
            len: posteriors.len(),
            n_classes,
            rows: rows.unwrap_or(posteriors.len() / n_classes.max(1)),
        })
    }
}

/// Parameters of [`TemperatureScaling::fit`].
///
/// | field | default | rule checked by [`TemperatureFitParams::validate`] |
/// |---|---|---|
/// | `min_temperature` | [`DEFAULT_MIN_TEMPERATURE`] = 0.05 | finite, > 0 |
/// | `max_temperature` | [`DEFAULT_MAX_TEMPERATURE`] = 100 | finite, > `min_temperature` |
/// | `log_temperature_tolerance` | [`DEFAULT_LOG_TEMPERATURE_TOLERANCE`] = 1e-6 | finite, > 0 |
/// | `floors` | [`DEFAULT_FLOORS`] | non-empty, each in (0, 0.1] |
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TemperatureFitParams {
    /// Lower end of the bracket.
    pub min_temperature: f64,
    /// Upper end of the bracket.
    pub max_temperature: f64,
    /// The search stops when the bracket on ln T is narrower than this.
    pub log_temperature_tolerance: f64,
    /// The floors ε to choose from (module docs).
    pub floors: Vec<f64>,
}

impl Default for TemperatureFitParams {
    fn default() -> Self {
        TemperatureFitParams {
            min_temperature: DEFAULT_MIN_TEMPERATURE,
            max_temperature: DEFAULT_MAX_TEMPERATURE,
            log_temperature_tolerance: DEFAULT_LOG_TEMPERATURE_TOLERANCE,
            floors: DEFAULT_FLOORS.to_vec(),
        }
    }
}

impl TemperatureFitParams {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`CalibrationError::InvalidParameter`] naming the field.
    pub fn validate(&self) -> Result<(), CalibrationError> {
        if !(self.min_temperature.is_finite() && self.min_temperature > 0.0) {
            return Err(CalibrationError::invalid(
                "min_temperature",
                self.min_temperature,
                "must be finite and > 0",
            ));
        }
        if !(self.max_temperature.is_finite() && self.max_temperature > self.min_temperature) {
            return Err(CalibrationError::invalid(
                "max_temperature",
                self.max_temperature,
                "must be finite and > min_temperature",
            ));
        }
        if !(self.log_temperature_tolerance.is_finite() && self.log_temperature_tolerance > 0.0) {
            return Err(CalibrationError::invalid(
                "log_temperature_tolerance",
                self.log_temperature_tolerance,
                "must be finite and > 0",
            ));
        }
        if self.floors.is_empty() {
            return Err(CalibrationError::invalid(
                "floors",
                "[]",
                "needs at least one floor",
            ));
        }
        self.floors
            .iter()
            .try_for_each(|&f| check_floor("floors", f))
    }
}

fn check_floor(field: &'static str, floor: f64) -> Result<(), CalibrationError> {
    if floor.is_finite() && floor > 0.0 && floor <= 0.1 {
        Ok(())
    } else {
        Err(CalibrationError::invalid(
            field,
            floor,
            "must be in (0, 0.1]",
        ))
    }
}

/// What [`TemperatureScaling::fit`] found.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TemperatureFit {
    /// The fitted map.
    pub scaling: TemperatureScaling,
    /// Mean NLL at T = 1 (nats per window).
    pub nll_before: f64,
    /// Mean NLL at the fitted T.
    pub nll_after: f64,
    /// NLL evaluations.
    pub evaluations: usize,
    /// The minimum lies at an end of the bracket (the true optimum may be
    /// beyond it).
    pub at_bound: bool,
    /// Windows fitted on.
    pub windows: usize,
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn identity_is_an_exact_copy_and_other_temperatures_sum_to_one() {
        let p = [0.7, 0.2, 0.1, 0.0];
        let mut out = [0.0; 4];
        TemperatureScaling::IDENTITY.apply(&p, &mut out);
        assert_eq!(out, p);
        for t in [0.1, 0.5, 2.0, 50.0] {
            TemperatureScaling::new(t).unwrap().apply(&p, &mut out);
            assert!((out.iter().sum::<f64>() - 1.0).abs() < 1e-14, "{t}");
            // The order of the classes is kept.
            assert!(out[0] > out[1] && out[1] > out[2] && out[2] >= out[3]);
            // The oracle: p^(1/T) / Σ p^(1/T) (the zero floored).
            let pow: Vec<f64> = p.iter().map(|v| v.max(PROB_FLOOR).powf(1.0 / t)).collect();
            let s: f64 = pow.iter().sum();
            for (o, w) in out.iter().zip(&pow) {
                assert!((o - w / s).abs() < 1e-14, "{t}: {o} vs {}", w / s);
            }
        }
    }

    #[test]
    fn parameters_are_checked() {
        for t in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(TemperatureScaling::new(t).is_err(), "{t}");
        }
        let field = |p: TemperatureFitParams| match p.validate() {
            Err(CalibrationError::InvalidParameter { field, .. }) => field,
            other => panic!("{other:?}"),
        };
        let d = TemperatureFitParams::default();
        d.validate().unwrap();
        assert_eq!(
            field(TemperatureFitParams {
                min_temperature: 0.0,
                ..d.clone()
            }),
            "min_temperature"
        );
        assert_eq!(
            field(TemperatureFitParams {
                max_temperature: 0.01,
                ..d.clone()
            }),
            "max_temperature"
        );
        assert_eq!(
            field(TemperatureFitParams {
                log_temperature_tolerance: f64::NAN,
                ..d.clone()
            }),
            "log_temperature_tolerance"
        );
        assert_eq!(
            field(TemperatureFitParams {
                floors: vec![],
                ..d.clone()
            }),
            "floors"
        );
        assert_eq!(
            field(TemperatureFitParams {
                floors: vec![1e-3, 0.5],
                ..d.clone()
            }),
            "floors"
        );
        assert!(TemperatureScaling::with_floor(2.0, 0.0).is_err());
        assert!(TemperatureScaling::with_floor(2.0, 1e-3).is_ok());
        let p: TemperatureFitParams = serde_json::from_str("{}").unwrap();
        assert_eq!(p, d);
    }

    #[test]
    fn bad_input_names_the_row() {
        let d = TemperatureFitParams::default();
        let row = |r: Result<TemperatureFit, CalibrationError>| match r {
            Err(CalibrationError::BadRow { row, .. }) => row,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            row(TemperatureScaling::fit(
                &[0.5, 0.5, 0.5, f64::NAN],
                2,
                &[0, 1],
                &d
            )),
            1
        );
        assert_eq!(row(TemperatureScaling::fit(&[0.5, 0.5], 2, &[2], &d)), 0);
        assert!(matches!(
            TemperatureScaling::fit(&[0.5, 0.5, 0.5], 2, &[0], &d),
            Err(CalibrationError::Shape { .. })
        ));
        assert!(matches!(
            TemperatureScaling::fit(&[], 2, &[], &d),
            Err(CalibrationError::Shape { .. })
        ));
    }

    #[test]
    fn a_minimum_beyond_the_bracket_is_reported() {
        // Always right at 0.9: the NLL falls as T → 0.
        let post: Vec<f64> = (0..20).flat_map(|_| [0.9, 0.1]).collect();
        let fit =
            TemperatureScaling::fit(&post, 2, &[0; 20], &TemperatureFitParams::default()).unwrap();
        assert!(fit.at_bound, "{fit:?}");
        assert_eq!(
            fit.scaling.floor, PROB_FLOOR,
            "no entry below any floor: a tie"
        );
        assert!((fit.scaling.temperature - DEFAULT_MIN_TEMPERATURE).abs() < 1e-4);
        assert!(fit.nll_after < fit.nll_before);
    }

    #[test]
    fn a_hard_zero_chooses_a_floor_instead_of_flattening_everything() {
        // A forest-like classifier: right at 0.95 on 97 % of the windows,
        // and 3 % confidently wrong with the true class at exactly 0. With
        // ε = 1e-300 the NLL wants a very large T; with a floor it does not.
        let mut post = vec![];
        let mut labels = vec![];
        for i in 0..400 {
            if i % 33 == 0 {
                post.extend([0.0, 1.0, 0.0]);
            } else {
                post.extend([0.95, 0.05, 0.0]);
            }
            labels.push(0);
        }
        let only_tiny = TemperatureFitParams {
            floors: vec![PROB_FLOOR],
            ..TemperatureFitParams::default()
        };
        let tiny = TemperatureScaling::fit(&post, 3, &labels, &only_tiny).unwrap();
        let chosen =
            TemperatureScaling::fit(&post, 3, &labels, &TemperatureFitParams::default()).unwrap();
        assert!(tiny.scaling.temperature > 20.0, "{tiny:?}");
        assert!(chosen.scaling.floor > PROB_FLOOR, "{chosen:?}");
        assert!(
            chosen.scaling.temperature < tiny.scaling.temperature / 4.0,
            "{chosen:?}"
        );
        assert!(chosen.nll_after < tiny.nll_after);
        // The map applied uses the floor fitted.
        let mut out = [0.0; 3];
        chosen.scaling.apply(&[0.0, 1.0, 0.0], &mut out);
        assert!(out[0] > 0.0 && out[2] > 0.0 && (out.iter().sum::<f64>() - 1.0).abs() < 1e-14);
    }
}
