//! Batched Gaussian log-densities for the EM inner loops.
//!
//! `terrain_dsp::Gaussian::log_pdf` solves L z = x − μ by forward substitution:
//! one division and a dependency chain per coordinate. EM evaluates n·k
//! densities per iteration, so this module inverts each Cholesky factor once
//! per iteration (U = L⁻¹, also lower triangular) and evaluates
//! ln N(x) = log_norm − ½‖U (x − μ)‖², whose d rows are independent
//! multiply-adds (what sklearn does with its precision Cholesky factors). The
//! row kernel is monomorphised for d ≤ 8 so that it unrolls. The tests check
//! it against `Gaussian::log_pdf`.

use terrain_dsp::Gaussian;

/// The k components of a mixture, prepared for batched evaluation.
pub(crate) struct Densities {
    d: usize,
    k: usize,
    /// k × d × d, row-major lower triangles of U_j = L_j⁻¹ (upper parts 0).
    inv: Vec<f64>,
    /// k × d means.
    means: Vec<f64>,
    /// ln of the normalising constants, −½ d ln 2π − Σ ln L_ii.
    log_norm: Vec<f64>,
}

impl Densities {
    /// Prepares the components (all of dimension d ≥ 1, validated Gaussians).
    pub(crate) fn new(comps: &[Gaussian]) -> Self {
        let d = comps.first().map_or(1, Gaussian::dim);
        let k = comps.len();
        let mut inv = vec![0.0; k * d * d];
        for (g, u) in comps.iter().zip(inv.chunks_exact_mut(d * d)) {
            let l = &g.chol;
            // Column c of U solves L u = e_c (forward substitution).
            for c in 0..d {
                for a in c..d {
                    let mut s = if a == c { 1.0 } else { 0.0 };
                    for b in c..a {
                        s -= l[a * d + b] * u[b * d + c];
                    }
                    u[a * d + c] = s / l[a * d + a];
                }
            }
        }
        Self {
            d,
            k,
            inv,
            means: comps.iter().flat_map(|g| g.mean.iter().copied()).collect(),
            log_norm: comps.iter().map(|g| g.log_norm).collect(),
        }
    }

    /// ln N(x_i; μ_j, Σ_j) for the rows of `xs` (row-major, d columns) into `out`
    /// (row-major, k columns), each plus `offset[j]`.
    pub(crate) fn eval_rows(&self, xs: &[f64], offset: &[f64], out: &mut [f64]) {
        match self.d {
            1 => self.rows_fixed::<1>(xs, offset, out),
            2 => self.rows_fixed::<2>(xs, offset, out),
            3 => self.rows_fixed::<3>(xs, offset, out),
            4 => self.rows_fixed::<4>(xs, offset, out),
            5 => self.rows_fixed::<5>(xs, offset, out),
            6 => self.rows_fixed::<6>(xs, offset, out),
            7 => self.rows_fixed::<7>(xs, offset, out),
            8 => self.rows_fixed::<8>(xs, offset, out),
            _ => self.rows_dyn(xs, offset, out),
        }
    }

    fn rows_fixed<const D: usize>(&self, xs: &[f64], offset: &[f64], out: &mut [f64]) {
        const B: usize = 4;
        let k = self.k;
        let n = xs.len() / D;
        let full = n / B * B;
        // Blocks of B rows, transposed, so that the inner loops run over rows
        // and vectorise.
        for (xb, ob) in xs[..full * D]
            .chunks_exact(B * D)
            .zip(out.chunks_exact_mut(B * k))
        {
            let mut xt = [[0.0; B]; D];
            for r in 0..B {
                for a in 0..D {
                    xt[a][r] = xb[r * D + a];
                }
            }
            for j in 0..k {
                let mu = &self.means[j * D..(j + 1) * D];
                let u = &self.inv[j * D * D..(j + 1) * D * D];
                let mut diff = [[0.0; B]; D];
                for a in 0..D {
                    for r in 0..B {
                        diff[a][r] = xt[a][r] - mu[a];
                    }
                }
                let mut maha = [0.0; B];
                for a in 0..D {
                    let mut z = [0.0; B];
                    for b in 0..=a {
                        let uab = u[a * D + b];
                        for r in 0..B {
                            z[r] += uab * diff[b][r];
                        }
                    }
                    for r in 0..B {
                        maha[r] += z[r] * z[r];
                    }
                }
                let c = self.log_norm[j] + offset[j];
                for r in 0..B {
                    ob[r * k + j] = c - 0.5 * maha[r];
                }
            }
        }
        for (row, o) in xs[full * D..]
            .chunks_exact(D)
            .zip(out[full * k..].chunks_exact_mut(k))
        {
            for j in 0..k {
                let mu = &self.means[j * D..(j + 1) * D];
                let u = &self.inv[j * D * D..(j + 1) * D * D];
                let mut diff = [0.0; D];
                for a in 0..D {
                    diff[a] = row[a] - mu[a];
                }
                let mut maha = 0.0;
                for a in 0..D {
                    let mut z = 0.0;
                    for b in 0..=a {
                        z += u[a * D + b] * diff[b];
                    }
                    maha += z * z;
                }
                o[j] = self.log_norm[j] + offset[j] - 0.5 * maha;
            }
        }
    }

    /// The kernel for d > 8: blocks of [`DYN_LANES`] rows transposed, as in
    /// [`rows_fixed`](Self::rows_fixed), so that every multiply-add runs over
    /// the rows of a block (independent lanes that vectorise) instead of one
    /// row's dependent chain. Each lane sums in the same order as the
    /// one-row loop of the tail, so a row's value does not depend on its block.
    fn rows_dyn(&self, xs: &[f64], offset: &[f64], out: &mut [f64]) {
        const B: usize = DYN_LANES;
        let (d, k) = (self.d, self.k);
        let n = xs.len() / d;
        let full = n / B * B;
        let mut xt = vec![[0.0; B]; d];
        let mut diff = vec![[0.0; B]; d];
        for (xb, ob) in xs[..full * d]
            .chunks_exact(B * d)
            .zip(out.chunks_exact_mut(B * k))
        {
            for r in 0..B {
                for (col, &v) in xt.iter_mut().zip(&xb[r * d..(r + 1) * d]) {
                    col[r] = v;
                }
            }
            for j in 0..k {
                let mu = &self.means[j * d..(j + 1) * d];
                let u = &self.inv[j * d * d..(j + 1) * d * d];
                for ((dc, xc), &m) in diff.iter_mut().zip(&xt).zip(mu) {
                    for r in 0..B {
                        dc[r] = xc[r] - m;
                    }
                }
                let mut maha = [0.0; B];
                for a in 0..d {
                    let mut z = [0.0; B];
                    for (&uab, db) in u[a * d..a * d + a + 1].iter().zip(&diff) {
                        for r in 0..B {
                            z[r] += uab * db[r];
                        }
                    }
                    for r in 0..B {
                        maha[r] += z[r] * z[r];
                    }
                }
                let c = self.log_norm[j] + offset[j];
                for r in 0..B {
                    ob[r * k + j] = c - 0.5 * maha[r];
                }
            }
        }
        let mut diff = vec![0.0; d];
        for (row, o) in xs[full * d..]
            .chunks_exact(d)
            .zip(out[full * k..].chunks_exact_mut(k))
        {
            for j in 0..k {
                let mu = &self.means[j * d..(j + 1) * d];
                let u = &self.inv[j * d * d..(j + 1) * d * d];
                for ((c, x), m) in diff.iter_mut().zip(row).zip(mu) {
                    *c = x - m;
                }
                let mut maha = 0.0;
                for a in 0..d {
                    let mut z = 0.0;
                    for (p, q) in u[a * d..a * d + a + 1].iter().zip(&diff) {
                        z += p * q;
                    }
                    maha += z * z;
                }
                o[j] = self.log_norm[j] + offset[j] - 0.5 * maha;
            }
        }
    }
}

/// Rows per block of the d > 8 kernel: two AVX2 registers of f64, so that
/// two independent multiply-add chains hide each other's latency.
const DYN_LANES: usize = 8;

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kernel (d ≤ 8 unrolled, d > 8 blocked) against `log_pdf`, on 19
    /// rows (whole blocks and a tail); and a row's value is the same bits
    /// whether it is evaluated in a block or alone.
    #[test]
    fn matches_the_dsp_log_pdf_for_every_dimension() {
        const N: usize = 19;
        for d in (1..=12).chain([17, 64]) {
            let mut cov = vec![0.0; d * d];
            for a in 0..d {
                for b in 0..d {
                    cov[a * d + b] =
                        0.3f64.powi((a as i32 - b as i32).abs()) * (1.0 + 0.1 * a as f64);
                }
            }
            let sym: Vec<f64> = (0..d * d)
                .map(|i| 0.5 * (cov[i] + cov[(i % d) * d + i / d]))
                .collect();
            let comps: Vec<Gaussian> = (0..3)
                .map(|j| {
                    Gaussian::new((0..d).map(|a| (a + j) as f64 * 0.7).collect(), &sym, 1e-6)
                        .unwrap()
                })
                .collect();
            let dens = Densities::new(&comps);
            let xs: Vec<f64> = (0..N * d).map(|i| (i as f64 * 0.37).sin() * 3.0).collect();
            let mut out = vec![0.0; N * 3];
            dens.eval_rows(&xs, &[0.0, 1.0, -2.0], &mut out);
            let mut s = vec![0.0; d];
            for (i, row) in xs.chunks(d).enumerate() {
                let mut alone = [0.0; 3];
                dens.eval_rows(row, &[0.0, 1.0, -2.0], &mut alone);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&alone), bits(&out[i * 3..i * 3 + 3]), "d={d}, row {i}");
                for (j, g) in comps.iter().enumerate() {
                    let want = g.log_pdf(row, &mut s) + [0.0, 1.0, -2.0][j];
                    let got = out[i * 3 + j];
                    assert!(
                        (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "d={d}: {got} vs {want}"
                    );
                }
            }
        }
    }
}
