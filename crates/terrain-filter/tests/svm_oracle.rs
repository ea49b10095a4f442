//! The SVM against scikit-learn / scipy / numpy fixtures made by
//! `scripts/fixtures/svm_fixtures.py` (versions recorded in each JSON), plus
//! property tests of the posterior.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::sync::OnceLock;

use proptest::prelude::*;
use serde::Deserialize;
use terrain_filter::classifiers::svm::{
    Coupling, Gamma, PlattFolds, PlattSigmoid, Svm, SvmParams, couple, coupling_scratch_len,
};
use terrain_filter::{Fit, PosteriorClassifier, TrainingSet};

fn fixture<T: for<'de> Deserialize<'de>>(name: &str) -> T {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    serde_json::from_str(&text).unwrap()
}

#[derive(Deserialize)]
struct Cases<T> {
    cases: Vec<T>,
}

#[derive(Deserialize)]
struct DecisionCase {
    name: String,
    c: f64,
    gamma: f64,
    tol: f64,
    dim: usize,
    n_classes: usize,
    x: Vec<f64>,
    y: Vec<u32>,
    x_test: Vec<f64>,
    decision: Vec<f64>,
    support: Vec<u32>,
    n_support: Vec<usize>,
    dual_coef: Vec<f64>,
    rho: Vec<f64>,
    decision_f64: Vec<f64>,
    dual_coef_f64: Vec<f64>,
    rho_f64: Vec<f64>,
}

fn params(c: f64, gamma: f64) -> SvmParams {
    SvmParams {
        platt_folds: PlattFolds::Shuffled,
        ..SvmParams::with_c_gamma(c, gamma)
    }
}

fn fit(x: &[f64], dim: usize, y: &[u32], k: usize, params: &SvmParams) -> Svm {
    let groups = vec![0u32; y.len()];
    let data = TrainingSet::new(x, dim, y, &groups, k).unwrap();
    Svm::fit(&data, params, 0).unwrap()
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

/// Decision values, support vectors, coefficients and ρ of every pairwise
/// machine against `SVC(kernel="rbf", C, gamma, tol=1e-10)`.
///
/// The dual is strictly convex, so both solvers approach one optimum; but
/// LIBSVM caches Q in f32, which leaves scikit-learn's coefficients up to
/// ~2e-6 (relative 2e-7 of C) and its decision values up to 6.4e-7 off the f64
/// optimum. The fixture also holds that optimum (scikit-learn's partition,
/// refined by a linear KKT solve and checked in f64), which ours must match
/// to 1e-8: our stopping tolerance 1e-10 times the conditioning (≤ 150) of
/// these systems. Against scikit-learn itself: decision values 1e-6,
/// coefficients 1e-6·C.
#[test]
fn pairwise_machines_match_sklearn() {
    let cases: Cases<DecisionCase> = fixture("svm_decision.json");
    for case in &cases.cases {
        let p = SvmParams {
            tol: case.tol,
            ..params(case.c, case.gamma)
        };
        let svm = fit(&case.x, case.dim, &case.y, case.n_classes, &p);
        let name = &case.name;
        assert_eq!(svm.support_counts(), case.n_support, "{name}: n_support");
        assert_eq!(svm.support_indices(), &case.support[..], "{name}: support");
        let n_pairs = svm.n_pairs();
        let mut scratch = vec![0.0; svm.scratch_len()];
        let mut dec = vec![0.0; n_pairs];
        let mut ours = Vec::new();
        for q in case.x_test.chunks_exact(case.dim) {
            svm.decision_values(q, &mut scratch, &mut dec).unwrap();
            ours.extend_from_slice(&dec);
        }
        let d_dec = max_abs_diff(&ours, &case.decision);
        let d_dec_f64 = max_abs_diff(&ours, &case.decision_f64);
        let d_coef = max_abs_diff(svm.dual_coef(), &case.dual_coef);
        let d_coef_f64 = max_abs_diff(svm.dual_coef(), &case.dual_coef_f64);
        let d_rho = max_abs_diff(svm.rho(), &case.rho);
        let d_rho_f64 = max_abs_diff(svm.rho(), &case.rho_f64);
        println!(
            "{name}: |Δ decision| {d_dec:.1e} (f64 optimum {d_dec_f64:.1e}), \
             |Δ coef| {d_coef:.1e} ({d_coef_f64:.1e}), |Δ rho| {d_rho:.1e} ({d_rho_f64:.1e})"
        );
        assert!(d_dec < 1e-6, "{name}: decision values off by {d_dec:e}");
        assert!(
            d_coef < 1e-6 * case.c,
            "{name}: dual_coef off by {d_coef:e}"
        );
        assert!(d_rho < 1e-6, "{name}: rho off by {d_rho:e}");
        assert!(
            d_dec_f64 < 1e-8,
            "{name}: decision vs f64 optimum {d_dec_f64:e}"
        );
        assert!(
            d_coef_f64 < 1e-8,
            "{name}: dual_coef vs f64 optimum {d_coef_f64:e}"
        );
        assert!(d_rho_f64 < 1e-8, "{name}: rho vs f64 optimum {d_rho_f64:e}");
        assert!(svm.report().pairs.iter().all(|r| r.converged));
    }
}

#[derive(Deserialize)]
struct PlattCase {
    name: String,
    dec: Vec<f64>,
    positive: Vec<bool>,
    a: f64,
    b: f64,
    objective: f64,
}

/// (A, B) against scipy's trust-exact minimum of the same objective (gradient
/// < 1e-9 there). Ours stops at |∇| < 1e-5 after Newton steps, whose last step
/// is quadratically small: relative 1e-6.
#[test]
fn platt_sigmoid_matches_scipy() {
    let cases: Cases<PlattCase> = fixture("svm_platt.json");
    for case in &cases.cases {
        let (s, report) = PlattSigmoid::fit(&case.dec, &case.positive).unwrap();
        assert!(report.converged, "{}: {report:?}", case.name);
        let rel_a = (s.a - case.a).abs() / case.a.abs();
        let rel_b = (s.b - case.b).abs() / case.b.abs();
        assert!(rel_a < 1e-6, "{}: A = {} vs {}", case.name, s.a, case.a);
        assert!(rel_b < 1e-6, "{}: B = {} vs {}", case.name, s.b, case.b);
        let obj = s.objective(&case.dec, &case.positive);
        assert!((obj - case.objective).abs() <= 1e-10 * case.objective.abs());
    }
}

#[derive(Deserialize)]
struct CouplingCase {
    name: String,
    k: usize,
    r: Vec<f64>,
    exact: Vec<f64>,
    libsvm_iteration: Vec<f64>,
    iteration_bound: f64,
}

/// The exact KKT solve against numpy's `linalg.solve` of the same system:
/// both are backward-stable solves of a well-conditioned (k+1)² system, 1e-10.
#[test]
fn exact_coupling_matches_numpy() {
    let cases: Cases<CouplingCase> = fixture("svm_coupling.json");
    for case in &cases.cases {
        let mut scratch = vec![0.0; coupling_scratch_len(case.k)];
        let mut p = vec![0.0; case.k];
        couple(Coupling::Exact, &case.r, case.k, &mut scratch, &mut p).unwrap();
        for (a, b) in p.iter().zip(&case.exact) {
            assert!(
                (a - b).abs() < 1e-10,
                "{}: {p:?} vs {:?}",
                case.name,
                case.exact
            );
        }
    }
}

/// LIBSVM's iteration against a numpy transcription of it (same arithmetic up
/// to summation order: 1e-12), and against the exact solution within the bound
/// its stopping rule implies, ‖M⁻¹‖∞·0.005/k (about 1e-3; the fixture records
/// it per matrix).
#[test]
fn libsvm_iteration_matches_its_transcription_and_the_exact_solution() {
    let cases: Cases<CouplingCase> = fixture("svm_coupling.json");
    for case in &cases.cases {
        let mut scratch = vec![0.0; coupling_scratch_len(case.k)];
        let mut p = vec![0.0; case.k];
        couple(
            Coupling::LibsvmIteration,
            &case.r,
            case.k,
            &mut scratch,
            &mut p,
        )
        .unwrap();
        for ((a, b), e) in p.iter().zip(&case.libsvm_iteration).zip(&case.exact) {
            assert!((a - b).abs() < 1e-12, "{}: {p:?}", case.name);
            assert!((a - e).abs() <= case.iteration_bound, "{}", case.name);
        }
    }
}

#[derive(Deserialize)]
struct EndToEndCase {
    name: String,
    c: f64,
    gamma: f64,
    dim: usize,
    n_classes: usize,
    x: Vec<f64>,
    y: Vec<u32>,
    x_test: Vec<f64>,
    proba: Vec<f64>,
    seed_spread_max_dp: f64,
}

/// `predict_proba` against `SVC(probability=True, random_state=0)` with
/// LIBSVM's shuffled internal CV: the folds differ (another RNG), so the
/// sigmoids are another draw of the same estimator. The fixture data are sized
/// so that scikit-learn's own spread over `random_state` is < 0.035; the
/// tolerance is |Δp| ≤ 0.05 and argmax agreement ≥ 98 % (ALGORITHMS.md §12),
/// for both couplings (scikit-learn uses the iteration).
#[test]
fn predict_proba_matches_sklearn() {
    let cases: Cases<EndToEndCase> = fixture("svm_end_to_end.json");
    for case in &cases.cases {
        assert!(case.seed_spread_max_dp < 0.035);
        let mut svm = fit(
            &case.x,
            case.dim,
            &case.y,
            case.n_classes,
            &params(case.c, case.gamma),
        );
        for coupling in [Coupling::Exact, Coupling::LibsvmIteration] {
            svm.set_coupling(coupling);
            let ours = svm.predict_batch(&case.x_test).unwrap();
            let k = case.n_classes;
            let max_dp = ours
                .iter()
                .zip(&case.proba)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            let n = ours.len() / k;
            let agree = ours
                .chunks_exact(k)
                .zip(case.proba.chunks_exact(k))
                .filter(|(a, b)| {
                    terrain_dsp::log_space::argmax(a) == terrain_dsp::log_space::argmax(b)
                })
                .count();
            let name = &case.name;
            println!(
                "{name} {coupling:?}: max |Δp| = {max_dp:.4}, argmax agreement {agree}/{n} \
                 (sklearn seed spread {:.4})",
                case.seed_spread_max_dp
            );
            assert!(max_dp <= 0.05, "{name} {coupling:?}: max |Δp| = {max_dp}");
            assert!(agree as f64 >= 0.98 * n as f64, "{name}: {agree}/{n}");
        }
    }
}

/// The leakage-safe fit (groups as folds, `PlattFolds::ByGroup`) on the same
/// data: same machines as with LIBSVM's folds, only the sigmoids differ.
#[test]
fn grouped_folds_change_only_the_sigmoids() {
    let cases: Cases<EndToEndCase> = fixture("svm_end_to_end.json");
    let case = &cases.cases[0];
    // Ten pseudo-runs per class, contiguous.
    let groups: Vec<u32> = (0..case.y.len() as u32).map(|t| t / 30).collect();
    let data = TrainingSet::new(&case.x, case.dim, &case.y, &groups, case.n_classes).unwrap();
    let grouped = SvmParams {
        platt_folds: PlattFolds::ByGroup,
        ..SvmParams::with_c_gamma(case.c, case.gamma)
    };
    let a = Svm::fit(&data, &grouped, 0).unwrap();
    let b = Svm::fit(&data, &params(case.c, case.gamma), 0).unwrap();
    assert_eq!(a.dual_coef(), b.dual_coef());
    assert_eq!(a.rho(), b.rho());
    assert_ne!(a.sigmoids(), b.sigmoids());
    let pa = a.predict_batch(&case.x_test).unwrap();
    let pb = b.predict_batch(&case.x_test).unwrap();
    let max_dp = pa
        .iter()
        .zip(&pb)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    assert!(max_dp < 0.1, "{max_dp}");
}

fn proptest_model() -> &'static Svm {
    static MODEL: OnceLock<Svm> = OnceLock::new();
    MODEL.get_or_init(|| {
        let cases: Cases<EndToEndCase> = fixture("svm_end_to_end.json");
        let case = &cases.cases[1];
        let p = SvmParams {
            gamma: Gamma::Value(case.gamma),
            ..params(case.c, case.gamma)
        };
        fit(&case.x, case.dim, &case.y, case.n_classes, &p)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Posteriors are distributions for any finite input, near or far from the
    /// data, with either coupling.
    #[test]
    fn posteriors_sum_to_one(
        x in prop::collection::vec(-1e3f64..1e3, 3),
        scale in prop::sample::select(vec![1e-3, 1.0, 1e3]),
    ) {
        let mut svm = proptest_model().clone();
        let x: Vec<f64> = x.iter().map(|v| v * scale / 1e3).collect();
        let mut scratch = vec![0.0; svm.scratch_len()];
        let mut p = vec![0.0; svm.n_classes()];
        for coupling in [Coupling::Exact, Coupling::LibsvmIteration] {
            svm.set_coupling(coupling);
            svm.posterior(&x, &mut scratch, &mut p).unwrap();
            prop_assert!(p.iter().all(|&v| (0.0..=1.0).contains(&v)));
            prop_assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }
}
