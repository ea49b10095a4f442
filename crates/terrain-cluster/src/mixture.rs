//! [`GaussianMixture`], the model shared by GMM-EM, MRF-EM and the
//! initialisations, and the E-/M-step kernels both EM variants use.
//!
//! Components are `terrain_dsp::Gaussian`s (Cholesky factors, ALGORITHMS.md
//! §0); the E-step evaluates their log-densities in batches through the
//! inverted factors (`density`, checked against `Gaussian::log_pdf`) and
//! normalises in the log domain: shift by the row maximum, exponentiate, scale
//! (the log-sum-exp of `terrain_dsp::log_space`, with one `exp` per entry
//! instead of two; its edge cases go to `log_space::log_normalize`). The
//! M-step uses the centred covariance form
//! Σ_j = Σ_i w_ij (x_i−μ_j)(x_i−μ_j)ᵀ / Σ_i w_ij + reg·I, in two passes (§4.2:
//! the printed E[xxᵀ] − μμᵀ form cancels badly).
//!
//! Both kernels run in parallel over fixed chunks of rows and reduce in chunk
//! order (`par`), so that their results do not depend on the number of
//! threads.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use terrain_dsp::{Gaussian, log_space};
use terrain_math::CheckError;

use crate::density::Densities;
use crate::error::{ClusterError, check_len, check_matrix, invalid};
use crate::fastmath::{LogSum, exp_in_place};
use crate::par::CHUNK_ROWS;
use crate::posteriors::Posteriors;

/// A k-component Gaussian mixture: weights π_j and full-covariance components.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaussianMixture {
    /// Mixing weights π_j, non-negative, summing to 1.
    pub weights: Vec<f64>,
    /// The k components, all of the same dimension d.
    pub components: Vec<Gaussian>,
}

impl GaussianMixture {
    /// From weights (normalised here) and components. Errors if the lengths
    /// differ, k = 0, the dimensions differ, or a weight is negative/non-finite
    /// or all are zero.
    pub fn new(mut weights: Vec<f64>, components: Vec<Gaussian>) -> Result<Self, ClusterError> {
        if components.is_empty() {
            return Err(invalid(
                "components",
                0,
                "a mixture needs at least one component",
            ));
        }
        check_len("mixture weights", weights.len(), components.len())?;
        let d = components[0].dim();
        if let Some(j) = components.iter().position(|g| g.dim() != d) {
            return Err(ClusterError::Check(CheckError::Length {
                what: "component mean",
                got: components[j].dim(),
                expected: d,
            }));
        }
        for g in &components {
            g.validate()?;
        }
        let sum: f64 = weights.iter().sum();
        if weights.iter().any(|w| !(w.is_finite() && *w >= 0.0)) || !(sum > 0.0 && sum.is_finite())
        {
            return Err(invalid(
                "weights",
                format!("{weights:?}"),
                "must be finite, ≥ 0 and not all zero",
            ));
        }
        log_space::normalize(&mut weights);
        Ok(Self {
            weights,
            components,
        })
    }

    /// From weights, row-major `k × d` means and row-major `k × d × d`
    /// covariances; `ridge·I` is added to each covariance. A covariance that is
    /// not positive definite is [`ClusterError::SingularCovariance`] (iteration 0).
    pub fn from_parameters(
        weights: Vec<f64>,
        means: &[f64],
        covariances: &[f64],
        ridge: f64,
    ) -> Result<Self, ClusterError> {
        let k = weights.len();
        if k == 0 || means.is_empty() || !means.len().is_multiple_of(k) {
            return Err(ClusterError::Check(CheckError::Length {
                what: "means",
                got: means.len(),
                expected: k.max(1) * (means.len() / k.max(1)).max(1),
            }));
        }
        let d = means.len() / k;
        check_len("covariances", covariances.len(), k * d * d)?;
        let comps = (0..k)
            .map(|j| {
                gaussian(
                    j,
                    0,
                    means[j * d..(j + 1) * d].to_vec(),
                    &covariances[j * d * d..(j + 1) * d * d],
                    ridge,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        Self::new(weights, comps)
    }

    /// Member means, covariances (1/n_j, plus `ridge·I`) and fractions of a hard
    /// labelling into k clusters, the k-means init of §4.2 and the PDDP init of
    /// §7.1. An empty cluster is [`ClusterError::EmptyComponent`] (iteration 0).
    pub fn from_labels(
        x: &[f64],
        d: usize,
        labels: &[u32],
        k: usize,
        ridge: f64,
    ) -> Result<Self, ClusterError> {
        let n = check_matrix(x, d)?;
        check_len("labels", labels.len(), n)?;
        if let Some(&l) = labels.iter().find(|&&l| l as usize >= k) {
            return Err(invalid("labels", l, "every label must be below k"));
        }
        let mut w = vec![0.0; n * k];
        for (row, &l) in w.chunks_exact_mut(k).zip(labels) {
            row[l as usize] = 1.0;
        }
        let (totals, comps) = weighted_gaussians(x, d, &w, k, ridge, 0)?;
        Self::new(totals, comps)
    }

    /// Number of components k.
    pub fn k(&self) -> usize {
        self.components.len()
    }

    /// Feature dimension d.
    pub fn dim(&self) -> usize {
        self.components[0].dim()
    }

    /// The E-step (eq. 3.21, log domain): responsibilities
    /// r_ij ∝ π_j N(x_i; μ_j, Σ_j) of the row-major `n × d` matrix `x`, and the
    /// log-likelihood Σ_i ln Σ_j π_j N(x_i; μ_j, Σ_j).
    pub fn posteriors(&self, x: &[f64], d: usize) -> Result<(Posteriors, f64), ClusterError> {
        self.check_data(x, d)?;
        let mut resp = vec![0.0; x.len() / d * self.k()];
        let ll = gmm_e_step(&self.components, &self.weights, x, d, &mut resp);
        Ok((Posteriors::from_normalised(resp, self.k()), ll))
    }

    /// Σ_i ln Σ_j π_j N(x_i; μ_j, Σ_j).
    pub fn log_likelihood(&self, x: &[f64], d: usize) -> Result<f64, ClusterError> {
        Ok(self.posteriors(x, d)?.1)
    }

    /// The M-step (§4.2): N_j = Σ_i r_ij, π_j = N_j/n, μ_j = Σ_i r_ij x_i / N_j,
    /// centred Σ_j plus `ridge·I`. `iteration` only labels errors.
    pub fn m_step(
        x: &[f64],
        d: usize,
        posteriors: &Posteriors,
        ridge: f64,
        iteration: usize,
    ) -> Result<Self, ClusterError> {
        let n = check_matrix(x, d)?;
        check_len("posterior rows", posteriors.len(), n)?;
        let (totals, comps) = weighted_gaussians(
            x,
            d,
            posteriors.as_slice(),
            posteriors.k(),
            ridge,
            iteration,
        )?;
        // π_j = N_j / n: `new` normalises by Σ_j N_j = n (to rounding).
        Self::new(totals, comps)
    }

    fn check_data(&self, x: &[f64], d: usize) -> Result<usize, ClusterError> {
        let n = check_matrix(x, d)?;
        check_len("feature row", d, self.dim())?;
        Ok(n)
    }
}

/// `Gaussian::new` with its refusal mapped to [`ClusterError::SingularCovariance`].
pub(crate) fn gaussian(
    component: usize,
    iteration: usize,
    mean: Vec<f64>,
    cov: &[f64],
    ridge: f64,
) -> Result<Gaussian, ClusterError> {
    let dim = mean.len();
    if !(ridge.is_finite() && ridge >= 0.0) {
        return Err(invalid("ridge", ridge, "must be finite and ≥ 0"));
    }
    Gaussian::new(mean, cov, ridge).map_err(|_| ClusterError::SingularCovariance {
        component,
        iteration,
        dim,
        ridge,
    })
}

/// Row-wise softmax of a chunk of log-scores (row-major, k columns), in place;
/// returns Σ_rows ln Σ_j exp(v_j). The log-sum-exp shift by each row's maximum,
/// then one [`exp_in_place`] over the whole chunk (a long loop that
/// vectorises; `log_space::log_normalize` calls `exp` twice per entry, row by
/// row, which is most of an E-step), then a scaling by 1/Σ. Rows that are all
/// `-inf` or hold a NaN/+∞ go to `log_space::log_normalize` (uniform).
pub(crate) fn softmax_rows(v: &mut [f64], k: usize) -> f64 {
    let mut max_sum = 0.0;
    let mut odd = Vec::new();
    for (i, r) in v.chunks_exact_mut(k).enumerate() {
        let m = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if m.is_finite() && !r.iter().any(|x| x.is_nan()) {
            r.iter_mut().for_each(|x| *x -= m);
            max_sum += m;
        } else {
            odd.push(i);
        }
    }
    let mut odd_sum = 0.0;
    if odd.is_empty() {
        exp_in_place(v);
    } else {
        for (i, r) in v.chunks_exact_mut(k).enumerate() {
            if odd.binary_search(&i).is_ok() {
                odd_sum += log_space::log_normalize(r);
            } else {
                exp_in_place(r);
            }
        }
    }
    let mut logs = LogSum::new();
    for (i, r) in v.chunks_exact_mut(k).enumerate() {
        if !odd.is_empty() && odd.binary_search(&i).is_ok() {
            continue;
        }
        // The sum is ≥ 1: the maximum contributes exp(0).
        let s: f64 = r.iter().sum();
        let inv = 1.0 / s;
        r.iter_mut().for_each(|x| *x *= inv);
        logs.add(s);
    }
    max_sum + logs.value() + odd_sum
}

/// GMM E-step into `resp` (row-major `n × k`); returns the log-likelihood.
pub(crate) fn gmm_e_step(
    comps: &[Gaussian],
    weights: &[f64],
    x: &[f64],
    d: usize,
    resp: &mut [f64],
) -> f64 {
    let k = comps.len();
    let dens = Densities::new(comps);
    let log_w: Vec<f64> = weights
        .iter()
        .map(|w| w.max(log_space::PROB_FLOOR).ln())
        .collect();
    let partial: Vec<f64> = x
        .par_chunks(CHUNK_ROWS * d)
        .zip(resp.par_chunks_mut(CHUNK_ROWS * k))
        .map(|(xs, rs)| {
            dens.eval_rows(xs, &log_w, rs);
            softmax_rows(rs, k)
        })
        .collect();
    partial.iter().sum()
}

/// Log-densities ln N(x_i; μ_j, Σ_j) into `out` (row-major `n × k`).
pub(crate) fn log_densities(comps: &[Gaussian], x: &[f64], d: usize, out: &mut [f64]) {
    let k = comps.len();
    let dens = Densities::new(comps);
    let zero = vec![0.0; k];
    x.par_chunks(CHUNK_ROWS * d)
        .zip(out.par_chunks_mut(CHUNK_ROWS * k))
        .for_each(|(xs, os)| dens.eval_rows(xs, &zero, os));
}

/// Weighted ML Gaussians of k components from row-major `n × k` weights
/// `w_ij ≥ 0`: returns (Σ_i w_ij, components). Two passes (means, then the
/// centred covariances), each reduced in chunk order.
pub(crate) fn weighted_gaussians(
    x: &[f64],
    d: usize,
    w: &[f64],
    k: usize,
    ridge: f64,
    iteration: usize,
) -> Result<(Vec<f64>, Vec<Gaussian>), ClusterError> {
    // Pass 1: totals and weighted sums.
    let partial: Vec<(Vec<f64>, Vec<f64>)> = x
        .par_chunks(CHUNK_ROWS * d)
        .zip(w.par_chunks(CHUNK_ROWS * k))
        .map(|(xs, ws)| {
            let mut tot = vec![0.0; k];
            let mut sum = vec![0.0; k * d];
            for (row, wr) in xs.chunks_exact(d).zip(ws.chunks_exact(k)) {
                for (j, &wij) in wr.iter().enumerate() {
                    tot[j] += wij;
                    for (s, v) in sum[j * d..(j + 1) * d].iter_mut().zip(row) {
                        *s += wij * v;
                    }
                }
            }
            (tot, sum)
        })
        .collect();
    let mut totals = vec![0.0; k];
    let mut sums = vec![0.0; k * d];
    for (t, s) in &partial {
        totals.iter_mut().zip(t).for_each(|(a, b)| *a += b);
        sums.iter_mut().zip(s).for_each(|(a, b)| *a += b);
    }
    gaussians_from_sums(x, d, w, totals, sums, ridge, iteration)
}

/// The second half of [`weighted_gaussians`], from the first pass's totals
/// Σ_i w_ij and sums Σ_i w_ij x_i (the MRF computes them in its fused step 5).
pub(crate) fn gaussians_from_sums(
    x: &[f64],
    d: usize,
    w: &[f64],
    totals: Vec<f64>,
    mut means: Vec<f64>,
    ridge: f64,
    iteration: usize,
) -> Result<(Vec<f64>, Vec<Gaussian>), ClusterError> {
    let k = totals.len();
    for j in 0..k {
        let t = totals[j];
        if !(t > 0.0 && t.is_finite()) {
            return Err(ClusterError::EmptyComponent {
                component: j,
                iteration,
                weight: t,
            });
        }
        means[j * d..(j + 1) * d].iter_mut().for_each(|m| *m /= t);
    }
    // Pass 2: centred scatter, lower triangles.
    let partial: Vec<Vec<f64>> = x
        .par_chunks(CHUNK_ROWS * d)
        .zip(w.par_chunks(CHUNK_ROWS * k))
        .map(|(xs, ws)| {
            let mut scatter = vec![0.0; k * d * d];
            match d {
                1 => scatter_fixed::<1>(xs, ws, &means, &mut scatter),
                2 => scatter_fixed::<2>(xs, ws, &means, &mut scatter),
                3 => scatter_fixed::<3>(xs, ws, &means, &mut scatter),
                4 => scatter_fixed::<4>(xs, ws, &means, &mut scatter),
                5 => scatter_fixed::<5>(xs, ws, &means, &mut scatter),
                6 => scatter_fixed::<6>(xs, ws, &means, &mut scatter),
                7 => scatter_fixed::<7>(xs, ws, &means, &mut scatter),
                8 => scatter_fixed::<8>(xs, ws, &means, &mut scatter),
                _ => scatter_dyn(xs, d, ws, &means, &mut scatter),
            }
            scatter
        })
        .collect();
    let mut scatter = vec![0.0; k * d * d];
    for s in &partial {
        scatter.iter_mut().zip(s).for_each(|(a, b)| *a += b);
    }
    let mut comps = Vec::with_capacity(k);
    let mut cov = vec![0.0; d * d];
    for j in 0..k {
        let s = &scatter[j * d * d..(j + 1) * d * d];
        for a in 0..d {
            for b in 0..=a {
                let v = s[a * d + b] / totals[j];
                cov[a * d + b] = v;
                cov[b * d + a] = v;
            }
        }
        comps.push(gaussian(
            j,
            iteration,
            means[j * d..(j + 1) * d].to_vec(),
            &cov,
            ridge,
        )?);
    }
    Ok((totals, comps))
}

/// Σ_i w_ij (x_i − μ_j)(x_i − μ_j)ᵀ (lower triangles) over the rows of one
/// chunk, added to `scatter` (k × D × D). Monomorphised so that it unrolls;
/// component-outer, over blocks of 4 rows with one accumulator lane per row,
/// so that the multiply-adds vectorise; the lanes are summed at the end.
fn scatter_fixed<const D: usize>(xs: &[f64], ws: &[f64], means: &[f64], scatter: &mut [f64]) {
    const B: usize = 4;
    let k = means.len() / D;
    let n = xs.len() / D;
    let full = n / B * B;
    for j in 0..k {
        let mut mu = [0.0; D];
        mu.copy_from_slice(&means[j * D..(j + 1) * D]);
        let mut acc = [[[0.0; B]; D]; D];
        for (xb, wb) in xs[..full * D]
            .chunks_exact(B * D)
            .zip(ws[..full * k].chunks_exact(B * k))
        {
            let mut c = [[0.0; B]; D];
            let mut wv = [0.0; B];
            for r in 0..B {
                wv[r] = wb[r * k + j];
                for a in 0..D {
                    c[a][r] = xb[r * D + a] - mu[a];
                }
            }
            for a in 0..D {
                let mut wa = [0.0; B];
                for r in 0..B {
                    wa[r] = wv[r] * c[a][r];
                }
                for b in 0..=a {
                    for r in 0..B {
                        acc[a][b][r] += wa[r] * c[b][r];
                    }
                }
            }
        }
        for (row, wr) in xs[full * D..]
            .chunks_exact(D)
            .zip(ws[full * k..].chunks_exact(k))
        {
            let wij = wr[j];
            let mut c = [0.0; D];
            for a in 0..D {
                c[a] = row[a] - mu[a];
            }
            for a in 0..D {
                for b in 0..=a {
                    acc[a][b][0] += wij * c[a] * c[b];
                }
            }
        }
        let s = &mut scatter[j * D * D..(j + 1) * D * D];
        for a in 0..D {
            for b in 0..=a {
                s[a * D + b] += acc[a][b].iter().sum::<f64>();
            }
        }
    }
}

/// [`scatter_fixed`] for d > 8. Component-outer, so that the component's
/// d × d scatter stays in L1 while the chunk streams past; rows with zero
/// weight are skipped, the others are centred into blocks of 4 and each
/// lower-triangle row of the scatter is loaded and stored once per block (its
/// four multiply-adds run along b, which vectorises).
fn scatter_dyn(xs: &[f64], d: usize, ws: &[f64], means: &[f64], scatter: &mut [f64]) {
    const B: usize = 4;
    let k = means.len() / d;
    let mut c = vec![0.0; B * d];
    let mut wv = [0.0; B];
    for j in 0..k {
        let mu = &means[j * d..(j + 1) * d];
        let s = &mut scatter[j * d * d..(j + 1) * d * d];
        let mut fill = 0;
        for (row, wr) in xs.chunks_exact(d).zip(ws.chunks_exact(k)) {
            let wij = wr[j];
            if wij == 0.0 {
                continue;
            }
            for ((ci, v), m) in c[fill * d..(fill + 1) * d].iter_mut().zip(row).zip(mu) {
                *ci = v - m;
            }
            wv[fill] = wij;
            fill += 1;
            if fill == B {
                scatter_block(s, d, &c, &wv);
                fill = 0;
            }
        }
        for r in 0..fill {
            let cr = &c[r * d..(r + 1) * d];
            for a in 0..d {
                let wa = wv[r] * cr[a];
                for (sv, cb) in s[a * d..a * d + a + 1].iter_mut().zip(&cr[..=a]) {
                    *sv += wa * cb;
                }
            }
        }
    }
}

/// s[a][b] += Σ_r w_r c_r[a] c_r[b] (b ≤ a) for the 4 centred rows of `c`.
#[inline]
fn scatter_block(s: &mut [f64], d: usize, c: &[f64], w: &[f64; 4]) {
    let (c0, rest) = c.split_at(d);
    let (c1, rest) = rest.split_at(d);
    let (c2, c3) = rest.split_at(d);
    for a in 0..d {
        let (w0, w1, w2, w3) = (w[0] * c0[a], w[1] * c1[a], w[2] * c2[a], w[3] * c3[a]);
        let n = a + 1;
        for ((((sv, x0), x1), x2), x3) in s[a * d..a * d + n]
            .iter_mut()
            .zip(&c0[..n])
            .zip(&c1[..n])
            .zip(&c2[..n])
            .zip(&c3[..n])
        {
            *sv += w0 * x0 + w1 * x1 + w2 * x2 + w3 * x3;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data() -> Vec<f64> {
        (0..50)
            .flat_map(|i| {
                let t = i as f64;
                [
                    (t * 0.3).sin() + if i < 25 { 0.0 } else { 4.0 },
                    (t * 0.7).cos(),
                ]
            })
            .collect()
    }

    #[test]
    fn weighted_gaussians_match_the_dsp_fit() {
        let x = data();
        let n = 50;
        let w: Vec<f64> = (0..n).flat_map(|i| [1.0 / (1.0 + i as f64), 0.5]).collect();
        let (tot, comps) = weighted_gaussians(&x, 2, &w, 2, 1e-6, 0).unwrap();
        for j in 0..2 {
            let wj: Vec<f64> = (0..n).map(|i| w[i * 2 + j]).collect();
            let g = Gaussian::fit_weighted(&x, 2, &wj, 1e-6).unwrap();
            assert!((tot[j] - wj.iter().sum::<f64>()).abs() < 1e-12);
            for (a, b) in comps[j].mean.iter().zip(&g.mean) {
                assert!((a - b).abs() < 1e-13);
            }
            for (a, b) in comps[j].covariance().iter().zip(g.covariance()) {
                assert!((a - b).abs() < 1e-13);
            }
        }
    }

    /// The blocked d > 8 scatter against the DSP fit: 3 components, some
    /// weights exactly zero, from 3 rows (no whole block) to 165.
    #[test]
    fn weighted_gaussians_above_eight_dimensions_match_the_dsp_fit() {
        for (d, n) in [(9, 3), (9, 55), (11, 59), (64, 5), (64, 165)] {
            let x: Vec<f64> = (0..n * d)
                .map(|i| ((i as f64) * 0.61).sin() + 0.01 * (i % d) as f64)
                .collect();
            let w: Vec<f64> = (0..n * 3)
                .map(|p| {
                    let (i, j) = (p / 3, p % 3);
                    if (i + j) % 5 == 0 {
                        0.0
                    } else {
                        1.0 / (1.0 + ((i * 7 + j) % 11) as f64)
                    }
                })
                .collect();
            let (tot, comps) = weighted_gaussians(&x, d, &w, 3, 1e-6, 0).unwrap();
            for j in 0..3 {
                let wj: Vec<f64> = (0..n).map(|i| w[i * 3 + j]).collect();
                let g = Gaussian::fit_weighted(&x, d, &wj, 1e-6).unwrap();
                assert!((tot[j] - wj.iter().sum::<f64>()).abs() < 1e-12);
                for (a, b) in comps[j].covariance().iter().zip(g.covariance()) {
                    assert!((a - b).abs() < 1e-12, "d = {d}: {a} vs {b}");
                }
            }
        }
    }

    #[test]
    fn e_step_is_normalised_and_sums_the_likelihood() {
        let x = data();
        let labels: Vec<u32> = (0..50).map(|i| u32::from(i >= 25)).collect();
        let m = GaussianMixture::from_labels(&x, 2, &labels, 2, 1e-6).unwrap();
        assert_eq!(m.weights, vec![0.5, 0.5]);
        let (p, ll) = m.posteriors(&x, 2).unwrap();
        let mut s = [0.0; 2];
        let mut want = 0.0;
        for (i, row) in x.chunks(2).enumerate() {
            let a = m.components[0].log_pdf(row, &mut s) + 0.5f64.ln();
            let b = m.components[1].log_pdf(row, &mut s) + 0.5f64.ln();
            let z = log_space::log_sum_exp(&[a, b]);
            want += z;
            assert!(((a - z).exp() - p.row(i)[0]).abs() < 1e-14);
            assert!((p.row(i).iter().sum::<f64>() - 1.0).abs() < 1e-15);
        }
        assert!((ll - want).abs() < 1e-10 * want.abs());
        assert_eq!(p.labels(), labels);
    }

    #[test]
    fn model_construction_errors() {
        let g = Gaussian::new(vec![0.0], &[1.0], 0.0).unwrap();
        let g2 = Gaussian::new(vec![0.0, 0.0], &[1.0, 0.0, 0.0, 1.0], 0.0).unwrap();
        assert!(GaussianMixture::new(vec![], vec![]).is_err());
        assert!(GaussianMixture::new(vec![1.0], vec![g.clone(), g.clone()]).is_err());
        assert!(GaussianMixture::new(vec![1.0, 1.0], vec![g.clone(), g2]).is_err());
        assert!(GaussianMixture::new(vec![-1.0, 2.0], vec![g.clone(), g.clone()]).is_err());
        assert!(GaussianMixture::new(vec![0.0, 0.0], vec![g.clone(), g.clone()]).is_err());
        let m = GaussianMixture::new(vec![1.0, 3.0], vec![g.clone(), g]).unwrap();
        assert_eq!(m.weights, vec![0.25, 0.75]);
        assert!(matches!(
            GaussianMixture::from_parameters(vec![1.0], &[0.0, 0.0], &[1.0, 1.0, 1.0, 1.0], 0.0),
            Err(ClusterError::SingularCovariance { component: 0, .. })
        ));
        assert!(matches!(
            GaussianMixture::from_labels(&[0.0, 1.0, 2.0], 1, &[0, 0, 0], 2, 1e-6),
            Err(ClusterError::EmptyComponent { component: 1, .. })
        ));
        assert!(GaussianMixture::from_labels(&[0.0, 1.0], 1, &[0, 5], 2, 1e-6).is_err());
    }
}
