//! The random GMM init of §4.2/§6.4.1: k random distinct rows as means,
//! π = 1/k, and (A29, the thesis gives no covariance) every Σ_j the global ML
//! covariance (or its diagonal, [`RandomCovariance`]) plus the ridge.

use terrain_dsp::Gaussian;

use super::RandomCovariance;
use crate::error::{ClusterError, check_matrix};
use crate::mixture::GaussianMixture;
use terrain_math::kmeans::random_rows;

/// The random init, rows drawn from stream `stream` of
/// `ChaCha8Rng::seed_from_u64(seed)`.
pub(crate) fn random_mixture(
    x: &[f64],
    d: usize,
    k: usize,
    seed: u64,
    stream: u64,
    ridge: f64,
    covariance: RandomCovariance,
) -> Result<GaussianMixture, ClusterError> {
    let n = check_matrix(x, d)?;
    if n < k || k == 0 {
        return Err(ClusterError::TooFewWindows {
            what: "the random init",
            got: n,
            needed: k.max(1),
            k,
        });
    }
    let singular = |_| ClusterError::SingularCovariance {
        component: 0,
        iteration: 0,
        dim: d,
        ridge,
    };
    let mut global = Gaussian::fit_weighted(x, d, &vec![1.0; n], ridge).map_err(singular)?;
    if covariance == RandomCovariance::GlobalDiagonal {
        // The ridge is already on the diagonal.
        let cov = global.covariance();
        let diag: Vec<f64> = (0..d * d)
            .map(|i| if i % (d + 1) == 0 { cov[i] } else { 0.0 })
            .collect();
        global = Gaussian::new(global.mean.clone(), &diag, 0.0).map_err(singular)?;
    }
    let comps = random_rows(n, k, seed, stream)
        .into_iter()
        .map(|i| Gaussian {
            mean: x[i * d..(i + 1) * d].to_vec(),
            ..global.clone()
        })
        .collect();
    GaussianMixture::new(vec![1.0; k], comps)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn means_are_rows_and_covariances_global() {
        let x: Vec<f64> = (0..40).map(|i| (i as f64 * 0.9).sin()).collect();
        let m = random_mixture(&x, 2, 3, 7, 0, 1e-6, RandomCovariance::Global).unwrap();
        assert_eq!(m.weights, vec![1.0 / 3.0; 3]);
        let g = Gaussian::fit_weighted(&x, 2, &[1.0; 20], 1e-6).unwrap();
        let mut means = vec![];
        for c in &m.components {
            assert_eq!(c.chol, g.chol);
            assert!(x.chunks(2).any(|r| r == c.mean.as_slice()));
            means.push(c.mean.clone());
        }
        means.dedup();
        assert_eq!(means.len(), 3);
        let g = RandomCovariance::Global;
        assert_eq!(m, random_mixture(&x, 2, 3, 7, 0, 1e-6, g).unwrap());
        assert_ne!(m, random_mixture(&x, 2, 3, 7, 1, 1e-6, g).unwrap());
        assert!(random_mixture(&x, 2, 21, 7, 0, 1e-6, g).is_err());
        let diag = random_mixture(&x, 2, 3, 7, 0, 1e-6, RandomCovariance::GlobalDiagonal).unwrap();
        let c = diag.components[0].covariance();
        let full = g_cov(&x);
        assert!(c[1] == 0.0 && (c[0] - full[0]).abs() < 1e-12 && (c[3] - full[3]).abs() < 1e-12);
        assert_eq!(diag.components[1].mean, m.components[1].mean);
    }

    fn g_cov(x: &[f64]) -> Vec<f64> {
        Gaussian::fit_weighted(x, 2, &[1.0; 20], 1e-6)
            .unwrap()
            .covariance()
    }
}
