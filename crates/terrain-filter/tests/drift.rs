//! Issue 12: every classifier stays usable on a drive where one near-constant
//! feature (the gravity bin: level 1256, sd 0.68 on one drive) is offset by a
//! small amount. Synthetic data: three classes separated in three ordinary
//! features (sd 1, means 1.5 apart), and a fourth feature at level 1000 whose
//! spread differs by class (sd 0.1, 0.2, 0.3; vibration leaks into the
//! gravity bin more on rough ground), the same mean for all. The test set is
//! drawn from the same distribution with that feature raised by 1.5 (0.15 %
//! of its level; 5–15 of its class sds). Fitted through the training path
//! (`LabelledRows::fit_with`: z-score, then the classifier's documented
//! defaults).
//!
//! Measured (unshifted → shifted average per-class TPR), with the floors
//! (sd floor 1 % of |mean|, GMM variance floor 0.1): svm 0.763 → 0.760,
//! mlp 0.747 → 0.747, knn 0.713 → 0.713, pnn 0.735 → 0.732, gmm 0.755 →
//! 0.755, forest 0.732 → 0.670, ferns 0.740 → 0.745. Without them (main at
//! 0417ee7): svm 0.762 → 0.333, mlp 0.772 → 0.438, knn 0.738 → 0.353, pnn
//! 0.692 → 0.460, gmm 0.780 → 0.335, forest and ferns as with them.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use terrain_dsp::ZScoreParams;
use terrain_eval::metrics::average_tpr;
use terrain_filter::PosteriorClassifier;
use terrain_filter::classifiers::gmm::GmmParams;
use terrain_filter::model::{ClassifierKind, ClassifierParams};
use terrain_filter::training::LabelledRows;

const D: usize = 4;
const OFFSET: f64 = 1.5;

fn normal(rng: &mut ChaCha8Rng) -> f64 {
    // Box–Muller.
    let u: f64 = rng.random::<f64>().max(1e-300);
    let v: f64 = rng.random();
    (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
}

/// `n` rows per class, row-major, with labels and groups of 20 rows.
fn draw(n: usize, seed: u64, offset: f64) -> (Vec<f64>, Vec<u32>, Vec<u32>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (mut x, mut y, mut g) = (vec![], vec![], vec![]);
    for c in 0..3u32 {
        for i in 0..n {
            for j in 0..3 {
                let mean = if j == c as usize { 1.5 } else { 0.0 };
                x.push(mean + normal(&mut rng));
            }
            let sd = [0.1, 0.2, 0.3][c as usize];
            x.push(1000.0 + sd * normal(&mut rng) + offset);
            y.push(c);
            g.push(c * 100 + (i / 20) as u32);
        }
    }
    (x, y, g)
}

/// Average per-class TPR on unshifted and on shifted test rows.
fn tprs(params: &ClassifierParams, normaliser: &ZScoreParams) -> (f64, f64) {
    let (x, y, g) = draw(200, 1, 0.0);
    let rows = LabelledRows {
        x: &x,
        d: D,
        labels: &y,
        groups: &g,
        n_classes: 3,
    };
    let all: Vec<usize> = (0..y.len()).collect();
    let (z, model) = rows.fit_with(&all, params, normaliser, 7).unwrap();
    let score = |offset: f64| {
        let (mut tx, ty, _) = draw(200, 2, offset);
        z.transform(&mut tx).unwrap();
        let p = model.predict_batch(&tx).unwrap();
        let pred: Vec<u32> = p
            .chunks_exact(3)
            .map(|r| terrain_dsp::log_space::argmax(r) as u32)
            .collect();
        average_tpr(&ty, &pred).unwrap()
    };
    (score(0.0), score(OFFSET))
}

/// The stated margin: the offset costs at most 3 points of average
/// per-class TPR, except for the forest.
const MARGIN: f64 = 0.03;
/// The forest's margin, 8 points: its splits are thresholds on the raw
/// values, invariant to any rescaling, so neither floor reaches it; a tree
/// that split on the tail of the near-constant feature sends every shifted
/// row to the same side (measured: 6.2 points). What fixes it is a feature
/// that does not drift (issue 12 item 1, the gravity bin).
const FOREST_MARGIN: f64 = 0.08;

#[test]
fn every_kind_keeps_its_accuracy_under_a_small_offset_of_a_near_constant_feature() {
    let mut report = vec![];
    let mut failed = false;
    for kind in ClassifierKind::ALL {
        let (plain, shifted) = tprs(&kind.default_params(), &ZScoreParams::CLASSIFICATION);
        report.push(format!("{kind}: {plain:.3} → {shifted:.3}"));
        // The classes are well separated in the ordinary features.
        let margin = if kind == ClassifierKind::Forest {
            FOREST_MARGIN
        } else {
            MARGIN
        };
        failed |= plain < 0.7 || shifted < plain - margin;
    }
    assert!(!failed, "unshifted → shifted TPR:\n{}", report.join("\n"));
}

#[test]
fn without_the_floors_the_distance_and_density_models_collapse() {
    // Main's normaliser and GMM (no sd floor, no variance floor): the offset
    // dominates every distance and density, and most rows go to one class.
    // This is the failure the floors fix; if it stops failing, the data above
    // no longer tests them.
    let bare_gmm = ClassifierParams::Gmm(GmmParams {
        var_floor: 0.0,
        ..GmmParams::default()
    });
    for params in [
        bare_gmm.clone(),
        ClassifierKind::Svm.default_params(),
        ClassifierKind::Knn.default_params(),
        ClassifierKind::Pnn.default_params(),
        ClassifierKind::Mlp.default_params(),
    ] {
        let (plain, shifted) = tprs(&params, &ZScoreParams::default());
        assert!(plain > 0.65, "{params:?}: {plain}");
        assert!(shifted < plain - 0.2, "{params:?}: {plain} → {shifted}");
    }
    // The sd floor alone does not help a full-covariance model (it is
    // invariant to rescaling a feature): the variance floor does.
    let (plain, z_only) = tprs(&bare_gmm, &ZScoreParams::CLASSIFICATION);
    assert!(z_only < plain - 0.2, "{plain} → {z_only}");
}
