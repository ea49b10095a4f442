//! The k-means GMM init of §4.2/§6.4.1: a k-means run gives the member means,
//! covariances (1/n_j, plus the ridge) and fractions.

use crate::error::ClusterError;
use crate::mixture::GaussianMixture;
use terrain_math::kmeans::{KMeans, KMeansInit, KMeansParams};

/// The k-means init; a random k-means init draws from stream `stream` of
/// `ChaCha8Rng::seed_from_u64(seed)`.
pub(crate) fn kmeans_mixture(
    x: &[f64],
    d: usize,
    k: usize,
    init: KMeansInit,
    seed: u64,
    stream: u64,
    ridge: f64,
) -> Result<GaussianMixture, ClusterError> {
    let params = KMeansParams {
        seed,
        ..KMeansParams::new(k).with_init(init)
    };
    let km = KMeans::fit_streams(x, d, &params, stream)?;
    GaussianMixture::from_labels(x, d, &km.labels, k, ridge)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn member_statistics_of_the_kmeans_labels() {
        let x: Vec<f64> = (0..60)
            .map(|i| if i < 30 { 0.0 } else { 10.0 } + (i as f64 * 0.7).sin())
            .collect();
        let m = kmeans_mixture(&x, 1, 2, KMeansInit::Kkz, 0, 0, 1e-6).unwrap();
        let km = KMeans::fit(&x, 1, &KMeansParams::new(2).with_init(KMeansInit::Kkz)).unwrap();
        for j in 0..2 {
            let members: Vec<f64> = x
                .iter()
                .zip(&km.labels)
                .filter(|(_, l)| **l as usize == j)
                .map(|(v, _)| *v)
                .collect();
            let mean = members.iter().sum::<f64>() / members.len() as f64;
            let var =
                members.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / members.len() as f64;
            assert!((m.components[j].mean[0] - mean).abs() < 1e-12);
            assert!((m.components[j].covariance()[0] - var - 1e-6).abs() < 1e-12);
            assert!((m.weights[j] - members.len() as f64 / 60.0).abs() < 1e-15);
        }
    }
}
