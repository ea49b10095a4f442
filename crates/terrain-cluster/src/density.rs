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

use nalgebra::{DMatrixView, DMatrixViewMut};
use terrain_dsp::Gaussian;

/// The k components of a mixture, prepared for batched evaluation.
pub(crate) struct Densities {
    d: usize,
    k: usize,
    /// k × d × d, row-major lower triangles of U_j = L_j⁻¹ (upper parts 0).
    inv: Vec<f64>,
    /// For d > 8: the same U_j column-major, for the matrix-product kernel
    /// (unit-stride views only: nalgebra 0.34's small-size fallback of
    /// `gemm` indexes a row-major view out of bounds).
    inv_col_major: Vec<f64>,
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
        let mut inv_col_major = Vec::new();
        if d > 8 {
            inv_col_major = vec![0.0; k * d * d];
            for (cm, u) in inv_col_major
                .chunks_exact_mut(d * d)
                .zip(inv.chunks_exact(d * d))
            {
                for a in 0..d {
                    for b in 0..=a {
                        cm[b * d + a] = u[a * d + b];
                    }
                }
            }
        }
        Self {
            d,
            k,
            inv,
            inv_col_major,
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

    /// The kernel for d > 8, where the per-row triangular products are
    /// O(d²) and dominate EM: per component, Z = U (X − μ)ᵀ for the whole
    /// block of rows as one matrix product (nalgebra hands it to
    /// `matrixmultiply`'s packed, SIMD GEMM), then ‖z_i‖² summed in four
    /// lanes. Batch code: the two n × d scratch matrices are allocated per
    /// call (per chunk of [`CHUNK_ROWS`](crate::par::CHUNK_ROWS) rows).
    fn rows_dyn(&self, xs: &[f64], offset: &[f64], out: &mut [f64]) {
        let (d, k) = (self.d, self.k);
        let n = xs.len() / d;
        let mut diff = vec![0.0; n * d];
        let mut z = vec![0.0; n * d];
        for j in 0..k {
            let mu = &self.means[j * d..(j + 1) * d];
            let u = &self.inv_col_major[j * d * d..(j + 1) * d * d];
            for (dr, xr) in diff.chunks_exact_mut(d).zip(xs.chunks_exact(d)) {
                for ((c, x), m) in dr.iter_mut().zip(xr).zip(mu) {
                    *c = x - m;
                }
            }
            // Column-major views: column i of `dt` and `zt` is row i.
            let dt = DMatrixView::from_slice(&diff, d, n);
            let uv = DMatrixView::from_slice(u, d, d);
            let mut zt = DMatrixViewMut::from_slice(&mut z, d, n);
            zt.gemm(1.0, &uv, &dt, 0.0);
            let c = self.log_norm[j] + offset[j];
            for (o, zr) in out.chunks_exact_mut(k).zip(z.chunks_exact(d)) {
                o[j] = c - 0.5 * sum_of_squares(zr);
            }
        }
    }
}

/// Σ v², in four independent lanes (a single chain of d dependent adds would
/// cost more than the matrix product that made `v`).
#[inline]
fn sum_of_squares(v: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let mut quads = v.chunks_exact(4);
    for q in &mut quads {
        for (a, x) in acc.iter_mut().zip(q) {
            *a += x * x;
        }
    }
    let tail: f64 = quads.remainder().iter().map(|x| x * x).sum();
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kernel (d ≤ 8 unrolled, d > 8 by matrix product) against
    /// `log_pdf`, on 1 to 19 rows (blocks and tails; below 6 rows nalgebra
    /// multiplies without `matrixmultiply`).
    #[test]
    fn matches_the_dsp_log_pdf_for_every_dimension() {
        for d in (1..=12).chain([17, 64]) {
            for nn in [1usize, 2, 3, 5, 6, 7, 19] {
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
                let xs: Vec<f64> = (0..nn * d).map(|i| (i as f64 * 0.37).sin() * 3.0).collect();
                let mut out = vec![0.0; nn * 3];
                dens.eval_rows(&xs, &[0.0, 1.0, -2.0], &mut out);
                let mut s = vec![0.0; d];
                for (i, row) in xs.chunks(d).enumerate() {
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
}
