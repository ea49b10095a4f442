//! The RBF kernel `K(a, b) = exp(−γ‖a − b‖²)`: a vectorisable `exp` for
//! non-positive arguments, the kernel-row cache of SMO training, and the blocked
//! support-vector layout of prediction.
//!
//! Everything is f64. LIBSVM caches kernel rows as f32 (`Qfloat`), which leaves
//! its coefficients ~1e-6 off the optimum; we keep f64 and reach it to ~1e-10.

/// Below this argument `exp` is under 3.3e-308: a kernel value that no
/// coefficient can see. Clamping here keeps `2^k` a normal number.
const EXP_MIN_ARG: f64 = -708.0;
/// 1.5·2^52: adding it rounds to an integer and leaves that integer in the low
/// mantissa bits (round-half-even), which SSE2 can do without `roundpd`.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// ln 2 split (fdlibm's `ln2_hi`, `ln2_lo`) into a high part whose low 21 bits
/// are zero, so that `k·LN2_HI` is exact for |k| ≤ 2^11 (Cody–Waite), and the rest.
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
/// Coefficients c_0..c_11 of the degree-11 polynomial with minimal maximum
/// relative error to e^r on |r| ≤ 1.0005·ln2/2 (Remez exchange in mpmath at 50
/// digits, rounded to f64): 3.1e-18 before rounding, under 1 ulp evaluated in
/// f64 by Horner. Two terms fewer than the Taylor series of the same accuracy.
const EXP_POLY: [f64; 12] = [
    1.0,
    1.0,
    0.500_000_000_000_001_8,
    0.166_666_666_666_661_66,
    0.041_666_666_666_492_075,
    0.008_333_333_333_560_174,
    0.001_388_888_895_141_025_3,
    0.000_198_412_694_314_540_2,
    2.480_148_632_058_812e-5,
    2.755_762_313_699_603e-6,
    2.763_236_801_919_757_7e-7,
    2.499_424_717_793_240_4e-8,
];

/// `e^x` for a kernel argument x ≤ 0 (positive rounding noise is fine: the
/// formula holds up to x = 709), within a few ulp of `f64::exp` for x ≥ −708,
/// and ≈ 3e-308 instead of the true (smaller) value below. Branch-free, so
/// loops over it vectorise:
/// x = k·ln2 + r with |r| ≤ ln2/2, e^r by a minimax polynomial, 2^k from the
/// exponent bits.
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f64) -> f64 {
    let x = if x < EXP_MIN_ARG { EXP_MIN_ARG } else { x };
    let t = x * LOG2_E + ROUND_MAGIC;
    let k = t - ROUND_MAGIC;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut p = EXP_POLY[11];
    for &c in EXP_POLY[..11].iter().rev() {
        p = p * r + c;
    }
    // t's bits are those of ROUND_MAGIC plus k (k ∈ [−1022, 0] here).
    let k_int = (t.to_bits() as i64).wrapping_sub(ROUND_MAGIC.to_bits() as i64);
    let scale = f64::from_bits((k_int.wrapping_add(1023) as u64) << 52);
    p * scale
}

/// Replaces every `v` by `exp(v)`; every `v` must be ≤ 0.
pub(crate) fn exp_nonpositive_in_place(values: &mut [f64]) {
    for v in values.iter_mut() {
        *v = exp_nonpositive(*v);
    }
}

/// ‖a − b‖².
#[inline]
pub(crate) fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// K(a, b) = exp(−γ‖a − b‖²).
#[inline]
pub(crate) fn rbf(gamma: f64, a: &[f64], b: &[f64]) -> f64 {
    exp_nonpositive(-gamma * squared_distance(a, b))
}

/// Σ a_i b_i with eight partial sums (so that it vectorises).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 8];
    let mut ca = a.chunks_exact(8);
    let mut cb = b.chunks_exact(8);
    for (x, y) in (&mut ca).zip(&mut cb) {
        for l in 0..8 {
            acc[l] += x[l] * y[l];
        }
    }
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    let s4 = [
        acc[0] + acc[4],
        acc[1] + acc[5],
        acc[2] + acc[6],
        acc[3] + acc[7],
    ];
    (s4[0] + s4[2]) + (s4[1] + s4[3]) + tail
}

/// Kernel rows of one class pair (`n` rows, row-major `n × dim` in `x`),
/// computed on demand and kept in a least-recently-used cache of at most
/// `max_rows` full rows. Shared by every SMO solve of the pair (the internal-CV
/// machines work on subsets of the same rows).
pub(crate) struct KernelCache<'a> {
    x: &'a [f64],
    dim: usize,
    gamma: f64,
    n: usize,
    max_rows: usize,
    /// Row storage, one slot of `n` values after another.
    data: Vec<f64>,
    /// Slot of each row, or `NONE`.
    slot_of: Vec<u32>,
    /// Row held by each slot.
    row_of: Vec<u32>,
    /// Last use of each slot.
    stamp: Vec<u64>,
    clock: u64,
    /// Rows computed so far (a cost counter for the fit report).
    computed: u64,
}

const NONE: u32 = u32::MAX;

impl<'a> KernelCache<'a> {
    /// A cache over `x` (`n × dim`) with a budget of `budget_bytes`.
    pub(crate) fn new(x: &'a [f64], dim: usize, gamma: f64, budget_bytes: f64) -> Self {
        let n = x.len() / dim.max(1);
        let per_row = (8 * n.max(1)) as f64;
        let max_rows = ((budget_bytes / per_row).floor() as usize).clamp(2, n.max(2));
        KernelCache {
            x,
            dim,
            gamma,
            n,
            max_rows,
            data: Vec::new(),
            slot_of: vec![NONE; n],
            row_of: Vec::new(),
            stamp: Vec::new(),
            clock: 0,
            computed: 0,
        }
    }

    /// Number of rows.
    pub(crate) fn len(&self) -> usize {
        self.n
    }

    /// Row `r` of the data.
    pub(crate) fn point(&self, r: usize) -> &'a [f64] {
        &self.x[r * self.dim..(r + 1) * self.dim]
    }

    /// Kernel rows computed so far.
    pub(crate) fn rows_computed(&self) -> u64 {
        self.computed
    }

    /// Makes row `r` resident without evicting the slot `keep`; returns its slot.
    fn ensure(&mut self, r: usize, keep: u32) -> u32 {
        self.clock += 1;
        let s = self.slot_of[r];
        if s != NONE {
            self.stamp[s as usize] = self.clock;
            return s;
        }
        let n = self.n;
        let s = if self.row_of.len() < self.max_rows {
            self.data.resize(self.data.len() + n, 0.0);
            self.row_of.push(r as u32);
            self.stamp.push(self.clock);
            (self.row_of.len() - 1) as u32
        } else {
            // Evict the least recently used slot other than `keep`
            // (max_rows ≥ 2, so there is one).
            let mut victim = 0usize;
            let mut oldest = u64::MAX;
            for (slot, &t) in self.stamp.iter().enumerate() {
                if slot as u32 != keep && t < oldest {
                    oldest = t;
                    victim = slot;
                }
            }
            self.slot_of[self.row_of[victim] as usize] = NONE;
            self.row_of[victim] = r as u32;
            self.stamp[victim] = self.clock;
            victim as u32
        };
        self.slot_of[r] = s;
        let (x, dim, gamma) = (self.x, self.dim, self.gamma);
        let a = &x[r * dim..(r + 1) * dim];
        let out = &mut self.data[s as usize * n..(s as usize + 1) * n];
        for (o, b) in out.iter_mut().zip(x.chunks_exact(dim)) {
            *o = -gamma * squared_distance(a, b);
        }
        exp_nonpositive_in_place(out);
        self.computed += 1;
        s
    }

    fn slot(&self, s: u32) -> &[f64] {
        let n = self.n;
        &self.data[s as usize * n..(s as usize + 1) * n]
    }

    /// Kernel row `r`: K(x_r, x_c) for every row c.
    pub(crate) fn row(&mut self, r: usize) -> &[f64] {
        let s = self.ensure(r, NONE);
        self.slot(s)
    }

    /// Kernel rows `a` and `b` at once.
    pub(crate) fn two_rows(&mut self, a: usize, b: usize) -> (&[f64], &[f64]) {
        let sa = self.ensure(a, NONE);
        let sb = self.ensure(b, sa);
        (self.slot(sa), self.slot(sb))
    }
}

/// Support vectors laid out for prediction: blocks of [`LANES`] vectors, each
/// block feature-major (`dim × LANES`), the last block padded with zeros, and
/// −γ‖s‖² of each vector. The kernel argument
/// −γ‖x − s‖² = −γ‖s‖² − γ‖x‖² + Σ_f (2γx_f)·s_f then accumulates for a whole
/// block in `LANES` independent sums, which the compiler keeps in vector
/// registers, at one multiply-add per feature (instead of a subtract, multiply
/// and add). Its rounding error, ~εγ(‖s‖² + ‖x‖²), is 1e-15 relative on a
/// kernel value for z-scored data.
#[derive(Debug, Clone, Default, PartialEq)]
pub(crate) struct SupportBlocks {
    blocks: Vec<f64>,
    neg_gamma_norms: Vec<f64>,
    gamma: f64,
    dim: usize,
    n: usize,
}

/// Support vectors per block.
pub(crate) const LANES: usize = 16;

impl SupportBlocks {
    /// Lays out the `n × dim` row-major support vectors `sv` for width γ.
    pub(crate) fn new(sv: &[f64], dim: usize, gamma: f64) -> Self {
        let n = sv.len() / dim.max(1);
        let n_blocks = n.div_ceil(LANES);
        let mut blocks = vec![0.0; n_blocks * LANES * dim];
        let mut neg_gamma_norms = vec![0.0; n_blocks * LANES];
        for (s, v) in sv.chunks_exact(dim.max(1)).enumerate() {
            let (b, l) = (s / LANES, s % LANES);
            for (f, &value) in v.iter().enumerate() {
                blocks[b * LANES * dim + f * LANES + l] = value;
            }
            neg_gamma_norms[s] = -gamma * v.iter().map(|a| a * a).sum::<f64>();
        }
        SupportBlocks {
            blocks,
            neg_gamma_norms,
            gamma,
            dim,
            n,
        }
    }

    /// Length of the kernel-value buffer: the number of vectors rounded up to
    /// whole blocks.
    pub(crate) fn padded_len(&self) -> usize {
        self.n.div_ceil(LANES) * LANES
    }

    /// Writes K(x, s) for every support vector s into `out[..padded_len()]`
    /// (the padding holds kernel values of zero vectors; ignore them).
    pub(crate) fn kernels(&self, x: &[f64], out: &mut [f64]) {
        let d = self.dim;
        if d == 0 {
            return;
        }
        let gamma = self.gamma;
        let x_term = -gamma * x.iter().map(|a| a * a).sum::<f64>();
        for ((blk, norms), o) in self
            .blocks
            .chunks_exact(d * LANES)
            .zip(self.neg_gamma_norms.chunks_exact(LANES))
            .zip(out.chunks_exact_mut(LANES))
        {
            let mut acc = [0.0f64; LANES];
            for l in 0..LANES {
                acc[l] = norms[l] + x_term;
            }
            for (col, &xf) in blk.chunks_exact(LANES).zip(x) {
                let w = 2.0 * gamma * xf;
                for l in 0..LANES {
                    acc[l] += col[l] * w;
                }
            }
            // Cancellation can leave +1e-15·γ where x = s, which
            // `exp_nonpositive` takes in its stride.
            o.copy_from_slice(&acc);
        }
        // A separate pass, so that the exponential vectorises on its own.
        exp_nonpositive_in_place(&mut out[..self.padded_len()]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_exp_matches_std_exp_to_a_few_ulp() {
        let mut worst: f64 = 0.0;
        let n = 200_000;
        for i in 0..=n {
            // Dense near 0 (where kernels live) and over the whole range.
            let x = -700.0 * (i as f64 / n as f64).powi(3);
            let want = x.exp();
            let got = exp_nonpositive(x);
            worst = worst.max(((got - want) / want).abs());
        }
        for i in 0..=1000 {
            let x = i as f64 / 1000.0;
            worst = worst.max(((exp_nonpositive(x) - x.exp()) / x.exp()).abs());
        }
        assert!(worst < 4.0 * f64::EPSILON, "worst relative error {worst:e}");
        assert_eq!(exp_nonpositive(0.0), 1.0);
        assert!(exp_nonpositive(-1e6) <= 3.4e-308);
        assert!(exp_nonpositive(f64::NEG_INFINITY) <= 3.4e-308);
    }

    #[test]
    fn dot_and_distance_are_plain_sums() {
        let a: Vec<f64> = (0..11).map(|i| i as f64 * 0.5).collect();
        let b: Vec<f64> = (0..11).map(|i| 1.0 - i as f64).collect();
        let want: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
        assert!((dot(&a, &b) - want).abs() < 1e-12);
        let want: f64 = a.iter().zip(&b).map(|(x, y)| (x - y).powi(2)).sum();
        assert!((squared_distance(&a, &b) - want).abs() < 1e-12);
    }

    #[test]
    fn cache_rows_equal_direct_kernels_under_eviction() {
        let dim = 3;
        let n = 9;
        let x: Vec<f64> = (0..n * dim)
            .map(|i| ((i * 7919) % 13) as f64 / 5.0)
            .collect();
        let gamma = 0.3;
        // Room for 2 rows only: every other request evicts.
        let mut cache = KernelCache::new(&x, dim, gamma, 2.0 * 8.0 * n as f64);
        for &(a, b) in &[(0, 1), (2, 3), (1, 2), (8, 0), (0, 8), (5, 5)] {
            let (ra, rb) = cache.two_rows(a, b);
            for c in 0..n {
                let pa = &x[a * dim..(a + 1) * dim];
                let pb = &x[b * dim..(b + 1) * dim];
                let pc = &x[c * dim..(c + 1) * dim];
                assert!((ra[c] - (-gamma * squared_distance(pa, pc)).exp()).abs() < 1e-15);
                assert!((rb[c] - (-gamma * squared_distance(pb, pc)).exp()).abs() < 1e-15);
            }
        }
        assert_eq!(cache.row(4)[4], 1.0);
    }

    #[test]
    fn blocked_kernels_equal_direct_kernels() {
        let dim = 5;
        let n = 19; // one full block and a padded one
        let sv: Vec<f64> = (0..n * dim)
            .map(|i| ((i * 31) % 17) as f64 / 7.0 - 1.0)
            .collect();
        let x = [0.1, -0.4, 0.9, 0.0, 1.5];
        let blocks = SupportBlocks::new(&sv, dim, 0.7);
        let mut out = vec![0.0; blocks.padded_len()];
        blocks.kernels(&x, &mut out);
        for s in 0..n {
            let want = (-0.7 * squared_distance(&sv[s * dim..(s + 1) * dim], &x)).exp();
            assert!((out[s] - want).abs() < 1e-14, "{s}");
        }
    }
}
