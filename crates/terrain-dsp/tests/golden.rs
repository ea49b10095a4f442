//! Golden values on real BorealTC windows, made by numpy
//! (`scripts/fixtures/dsp_golden.py`; the numpy version is in the fixture's
//! `generator` field). Agreement is required to 1e-9 relative, or to the DFT's
//! own rounding bound for bins near zero.

// Test and bench code: a failed unwrap is a failed run with a location.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use serde::Deserialize;
use serde_json::Value;
use terrain_dsp::{
    AmplitudeSpectrum, LD_LEN, LogBinning, LowDimensionalDescriptor, LowEnergy, Pca, ZScore, oracle,
};

fn fixture() -> Value {
    serde_json::from_str(include_str!("fixtures/golden.json")).unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    Vec::deserialize(v).unwrap()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    Vec::deserialize(v).unwrap()
}

/// `|got − want| ≤ max(1e-9·|want|, abs_floor)`.
fn close(what: &str, got: &[f64], want: &[f64], abs_floor: f64) {
    assert_eq!(got.len(), want.len(), "{what}: length");
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        let tol = (1e-9 * w.abs()).max(abs_floor);
        assert!(
            (g - w).abs() <= tol,
            "{what}[{i}]: {g} vs numpy {w} (tol {tol:e})"
        );
    }
}

#[test]
fn das_lb_ld_le_match_numpy_on_real_windows() {
    let fx = fixture();
    assert!(fx["generator"]["numpy"].as_str().is_some());
    let m = fx["window"].as_u64().unwrap() as usize;
    let mut das = AmplitudeSpectrum::new(m).unwrap();
    let lb = LogBinning::new(m / 2).unwrap();
    let le = LowEnergy::new(6, m / 2).unwrap();
    let windows = fx["windows"].as_array().unwrap();
    assert!(windows.len() >= 30, "fixture has {} windows", windows.len());
    for w in windows {
        let what = format!(
            "{} window {} {}",
            w["run_id"].as_str().unwrap(),
            w["window"],
            w["channel"].as_str().unwrap()
        );
        let x = floats(&w["samples"]);
        let floor = oracle::dft_tolerance(&x);
        let mut a = vec![0.0; m / 2];
        das.compute(&x, &mut a).unwrap();
        close(&format!("{what} DAS"), &a, &floats(&w["das"]), floor);
        // The naive DFT agrees with numpy too: the oracle itself is checked.
        close(
            &format!("{what} naive DFT"),
            &oracle::amplitude_spectrum(&x),
            &floats(&w["das"]),
            floor,
        );
        let mut b = [0.0; 6];
        lb.compute(&a, &mut b).unwrap();
        close(&format!("{what} LB"), &b, &floats(&w["lb"]), floor);
        close(
            &format!("{what} LB oracle"),
            &oracle::log_binning_64(&a),
            &floats(&w["lb"]),
            floor,
        );
        let mut e = [0.0; 6];
        le.compute(&a, &mut e).unwrap();
        close(&format!("{what} LE6"), &e, &floats(&w["le6"]), floor);
        let mut d = [0.0; LD_LEN];
        LowDimensionalDescriptor.compute(&x, &mut d).unwrap();
        close(&format!("{what} LD"), &d, &floats(&w["ld"]), 0.0);
    }
}

#[test]
fn zscore_and_pca_match_numpy() {
    let fx = fixture();
    let case = &fx["zscore_pca"];
    let rows = matrix(&case["rows"]);
    let d = rows[0].len();
    let mut flat: Vec<f64> = rows.concat();
    let z = ZScore::fit(&flat, d).unwrap();
    close("mean", &z.mean, &floats(&case["mean"]), 0.0);
    close("sd", &z.sd, &floats(&case["sd"]), 0.0);
    z.transform(&mut flat).unwrap();

    let want_eig = floats(&case["eigenvalues"]);
    let m = want_eig.len();
    let pca = Pca::fit(&flat, d, m).unwrap();
    // Eigenvalues of a 12×12 covariance: eigen-solvers agree to a few ε·λ_max.
    let eig_floor = 1e-12 * want_eig[0];
    close("eigenvalues", &pca.eigenvalues, &want_eig, eig_floor);
    // Eigenvectors are only as well determined as their eigenvalue gaps allow:
    // the error of a vector is about ε·λ_max / gap.
    let want_comp = matrix(&case["components"]);
    for (i, want) in want_comp.iter().enumerate() {
        let gap_lo = if i + 1 < m {
            want_eig[i] - want_eig[i + 1]
        } else {
            f64::INFINITY
        };
        let gap_hi = if i > 0 {
            want_eig[i - 1] - want_eig[i]
        } else {
            f64::INFINITY
        };
        let gap = gap_lo.min(gap_hi);
        assert!(
            gap > 1e-3 * want_eig[0],
            "component {i} is degenerate in the fixture"
        );
        let tol = 1e3 * f64::EPSILON * want_eig[0] / gap;
        close(
            &format!("component {i}"),
            &pca.components[i * d..(i + 1) * d],
            want,
            tol.max(1e-9),
        );
    }
    let proj = pca.transform(&flat).unwrap();
    let want_proj = matrix(&case["projections"]);
    for (r, want) in want_proj.iter().enumerate() {
        close(
            &format!("projection row {r}"),
            &proj[r * m..(r + 1) * m],
            want,
            1e-9,
        );
    }
}
