//! SVM with Platt scaling and Wu–Lin–Weng coupling, LIBSVM-equivalent
//! (ALGORITHMS.md §2.1).
//!
//! - **Machines:** an RBF C-SVC, `K(a, b) = exp(−γ‖a − b‖²)`, per class pair
//!   (one-vs-one, k(k−1)/2 machines), trained by SMO with LIBSVM's second-order
//!   working-set selection and shrinking ([`SvmParams`]: C, γ, tolerance, cache).
//! - **Pairwise probabilities:** r_ij = clamp(1/(1 + exp(A_ij f_ij + B_ij)),
//!   1e-7, 1 − 1e-7), r_ji = 1 − r_ij, with a [`PlattSigmoid`] per pair fitted by
//!   Newton with backtracking on decision values of an internal 5-fold CV. The
//!   folds are LIBSVM's shuffle by default ([`PlattFolds::Shuffled`]) or whole
//!   runs ([`PlattFolds::ByGroup`], ALGORITHMS.md A5); see [`PlattFolds`] for
//!   why the default departs from A5 here.
//! - **Posterior:** for k = 2, (r_01, r_10); otherwise Wu–Lin–Weng method 2
//!   ([`couple`]), exactly ([`Coupling::Exact`]) or by LIBSVM's iteration
//!   ([`Coupling::LibsvmIteration`]).
//!
//! Features are expected z-scored with training statistics (so that
//! [`Gamma::InverseDim`] matches scikit-learn's `gamma="scale"`); classes are
//! the indices `0..k` of the training labels. The posterior of one window
//! computes each support vector's kernel value once (shared by the k−1 machines
//! it belongs to) into the caller's scratch and does not allocate.
//!
//! ```
//! use terrain_filter::classifiers::svm::{Svm, SvmParams};
//! use terrain_filter::{Fit, PosteriorClassifier, TrainingSet};
//!
//! // Two runs per class of z-scored 1-D features.
//! let x = [-1.2, -1.0, -0.8, -0.9, 0.9, 1.1, 0.8, 1.3];
//! let y = [0, 0, 0, 0, 1, 1, 1, 1];
//! let runs = [0, 0, 1, 1, 2, 2, 3, 3];
//! let data = TrainingSet::new(&x, 1, &y, &runs, 2)?;
//! let svm = Svm::fit(&data, &SvmParams::default(), 0)?;
//! let mut scratch = vec![0.0; svm.scratch_len()];
//! let mut p = [0.0; 2];
//! svm.posterior(&[1.0], &mut scratch, &mut p)?;
//! assert!((p[0] + p[1] - 1.0).abs() < 1e-12);
//! # Ok::<(), terrain_filter::ClassifierError>(())
//! ```

mod coupling;
mod folds;
mod kernel;
mod model;
mod params;
mod platt;
mod smo;
mod train;

pub use coupling::{couple, coupling_scratch_len};
pub use folds::CvSplit;
pub use model::{MIN_PAIRWISE_PROB, PairReport, Svm, SvmFitReport};
pub use params::{Coupling, Gamma, PlattFolds, SvmParams};
pub use platt::{PlattReport, PlattSigmoid};

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ClassifierError, Fit, PosteriorClassifier, TrainingSet};
    use terrain_math::CheckError;

    /// Three overlapping 2-D classes, four runs per class, rows in run order.
    fn blobs(per_run: usize) -> (Vec<f64>, Vec<u32>, Vec<u32>) {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let centres = [(0.0, 0.0), (1.2, 0.3), (0.4, 1.1)];
        let (mut x, mut y, mut g) = (Vec::new(), Vec::new(), Vec::new());
        for (c, &(cx, cy)) in centres.iter().enumerate() {
            for run in 0..4 {
                for _ in 0..per_run {
                    x.push(cx + next());
                    x.push(cy + next());
                    y.push(c as u32);
                    g.push((4 * c + run) as u32);
                }
            }
        }
        (x, y, g)
    }

    fn fitted(params: &SvmParams, seed: u64) -> (Svm, Vec<f64>) {
        let (x, y, g) = blobs(12);
        let data = TrainingSet::new(&x, 2, &y, &g, 3).unwrap();
        (Svm::fit(&data, params, seed).unwrap(), x)
    }

    #[test]
    fn posteriors_are_distributions_for_both_couplings() {
        let (mut svm, x) = fitted(&SvmParams::default(), 1);
        let mut scratch = vec![0.0; svm.scratch_len()];
        for coupling in [Coupling::Exact, Coupling::LibsvmIteration] {
            svm.set_coupling(coupling);
            let post = svm.predict_batch(&x).unwrap();
            for p in post.chunks_exact(3) {
                assert!(p.iter().all(|&v| (0.0..=1.0).contains(&v)));
                assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            }
            let mut out = [0.0; 3];
            svm.posterior(&x[..2], &mut scratch, &mut out).unwrap();
            assert_eq!(&out[..], &post[..3]);
        }
        assert_eq!(svm.report().pairs.len(), 3);
        assert!(
            svm.report()
                .pairs
                .iter()
                .all(|p| p.converged && p.cv_converged)
        );
        assert!(
            svm.report()
                .pairs
                .iter()
                .all(|p| p.cv_split == CvSplit::Shuffled),
            "the default Platt folds are LIBSVM's shuffle"
        );
        let by_group = SvmParams {
            platt_folds: PlattFolds::ByGroup,
            ..SvmParams::default()
        };
        let (grouped, _) = fitted(&by_group, 1);
        assert!(
            grouped
                .report()
                .pairs
                .iter()
                .all(|p| p.cv_split == CvSplit::Groups)
        );
    }

    #[test]
    fn same_seed_gives_a_bit_identical_model_and_seeds_matter() {
        for folds in [PlattFolds::ByGroup, PlattFolds::Shuffled] {
            let params = SvmParams {
                platt_folds: folds,
                ..SvmParams::default()
            };
            let (a, _) = fitted(&params, 42);
            let (b, _) = fitted(&params, 42);
            assert_eq!(a, b);
            assert_eq!(
                serde_json::to_string(&a).unwrap(),
                serde_json::to_string(&b).unwrap()
            );
            let (c, _) = fitted(&params, 43);
            // The machines do not depend on the seed, the sigmoids do.
            assert_eq!(a.dual_coef(), c.dual_coef());
            assert_ne!(a.sigmoids(), c.sigmoids());
        }
    }

    #[test]
    fn invalid_params_are_rejected_by_fit() {
        let (x, y, g) = blobs(3);
        let data = TrainingSet::new(&x, 2, &y, &g, 3).unwrap();
        let bad = SvmParams {
            c: -1.0,
            ..SvmParams::default()
        };
        assert!(matches!(
            Svm::fit(&data, &bad, 0),
            Err(ClassifierError::Check(CheckError::InvalidParam {
                field: "c",
                ..
            }))
        ));
    }

    #[test]
    fn bad_rows_and_buffers_are_rejected() {
        let (svm, _) = fitted(&SvmParams::default(), 0);
        let mut scratch = vec![0.0; svm.scratch_len()];
        let mut out = [0.0; 3];
        assert!(matches!(
            svm.posterior(&[0.0, f64::NAN], &mut scratch, &mut out),
            Err(ClassifierError::Check(CheckError::NonFinite {
                index: 1,
                ..
            }))
        ));
        assert!(matches!(
            svm.posterior(&[f64::INFINITY, 0.0], &mut scratch, &mut out),
            Err(ClassifierError::Check(CheckError::NonFinite {
                index: 0,
                ..
            }))
        ));
        assert!(svm.posterior(&[0.0], &mut scratch, &mut out).is_err());
        assert!(
            svm.posterior(&[0.0, 0.0], &mut scratch[..3], &mut out)
                .is_err()
        );
        assert!(
            svm.posterior(&[0.0, 0.0], &mut scratch, &mut out[..2])
                .is_err()
        );
        let mut dec = [0.0; 3];
        assert!(
            svm.decision_values(&[0.0, f64::NAN], &mut scratch, &mut dec)
                .is_err()
        );
        assert!(svm.predict_batch(&[0.0, 1.0, 2.0]).is_err());
    }

    #[test]
    fn serde_round_trip_and_validation_of_deserialised_state() {
        let (svm, x) = fitted(&SvmParams::default(), 3);
        let text = serde_json::to_string(&svm).unwrap();
        let back: Svm = serde_json::from_str(&text).unwrap();
        assert_eq!(back, svm);
        assert_eq!(
            back.predict_batch(&x).unwrap(),
            svm.predict_batch(&x).unwrap()
        );

        let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
        let corrupt = |f: &dyn Fn(&mut serde_json::Value)| {
            let mut w = v.clone();
            f(&mut w);
            serde_json::from_value::<Svm>(w).is_err()
        };
        assert!(corrupt(&|w| {
            w["rho"].as_array_mut().unwrap().pop();
        }));
        assert!(corrupt(&|w| {
            w["dual_coef"].as_array_mut().unwrap().pop();
        }));
        assert!(corrupt(&|w| {
            w["support_vectors"]
                .as_array_mut()
                .unwrap()
                .push(0.0.into());
        }));
        assert!(corrupt(&|w| w["sv_start"][1] = 10_000.into()));
        assert!(corrupt(&|w| w["gamma"] = (-1.0).into()));
        assert!(corrupt(&|w| w["n_classes"] = 1.into()));
        assert!(corrupt(&|w| w["sigmoids"][0]["a"] = serde_json::Value::Null));
        assert!(corrupt(&|w| w["unknown"] = 1.into()));
        // A model without its fit report is still a model.
        v.as_object_mut().unwrap().remove("report");
        let bare: Svm = serde_json::from_value(v).unwrap();
        assert!(bare.report().pairs.is_empty());
        bare.validate().unwrap();
    }

    #[test]
    fn two_classes_return_the_pairwise_probability() {
        let (x, y, g) = blobs(10);
        // Keep classes 0 and 1 only.
        let keep: Vec<usize> = (0..y.len()).filter(|&t| y[t] < 2).collect();
        let x2: Vec<f64> = keep
            .iter()
            .flat_map(|&t| [x[2 * t], x[2 * t + 1]])
            .collect();
        let y2: Vec<u32> = keep.iter().map(|&t| y[t]).collect();
        let g2: Vec<u32> = keep.iter().map(|&t| g[t]).collect();
        let data = TrainingSet::new(&x2, 2, &y2, &g2, 2).unwrap();
        let svm = Svm::fit(&data, &SvmParams::default(), 0).unwrap();
        let mut scratch = vec![0.0; svm.scratch_len()];
        let (mut p, mut dec) = ([0.0; 2], [0.0; 1]);
        svm.posterior(&[0.1, 0.2], &mut scratch, &mut p).unwrap();
        svm.decision_values(&[0.1, 0.2], &mut scratch, &mut dec)
            .unwrap();
        let r = svm.sigmoids()[0].probability(dec[0]);
        assert!((p[0] - r).abs() < 1e-15 && (p[1] - (1.0 - r)).abs() < 1e-15);
    }

    #[test]
    fn one_run_per_class_uses_contiguous_blocks() {
        let (x, y, _) = blobs(6);
        let g: Vec<u32> = y.clone();
        let data = TrainingSet::new(&x, 2, &y, &g, 3).unwrap();
        let by_group = SvmParams {
            platt_folds: PlattFolds::ByGroup,
            ..SvmParams::default()
        };
        let svm = Svm::fit(&data, &by_group, 0).unwrap();
        assert!(
            svm.report()
                .pairs
                .iter()
                .all(|p| p.cv_split == CvSplit::ContiguousBlocks && p.cv_degenerate_folds == 0)
        );
    }

    #[test]
    fn tiny_classes_are_handled() {
        // One row in class 2: its CV folds are degenerate, the model is fine.
        let x = [0.0, 0.1, 0.2, 1.0, 1.1, 1.2, 5.0];
        let y = [0, 0, 0, 1, 1, 1, 2];
        let g = [0, 1, 2, 3, 4, 5, 6];
        let data = TrainingSet::new(&x, 1, &y, &g, 3).unwrap();
        let svm = Svm::fit(&data, &SvmParams::default(), 0).unwrap();
        let post = svm.predict_batch(&x).unwrap();
        assert!(post.iter().all(|v| v.is_finite()));
        assert_eq!(
            svm.support_counts().iter().sum::<usize>(),
            svm.support_indices().len()
        );
    }
}
