//! The neighbour mixtures z_{N_i} = Σ_{l≠i} λ_il z_l of MRF-EM (ALGORITHMS.md
//! §5.1, dissertation §6.3.1): a per-component 1-D convolution along time with
//! the centre tap zeroed.
//!
//! S is the **total** neighbour count (even); h = S/2 taps on each side. The
//! default Gaussian kernel has λ_o ∝ exp(−o²/(2σ²)) with σ = S/2 = h (A30).
//!
//! **Sequences and ends (A31).** Neighbours never cross a sequence boundary.
//! Within h of a sequence end, the out-of-range taps are dropped and the rest
//! renormalised, so every row's weights sum to 1 ([`Boundary::Renormalise`]).
//! (Away from the ends λ is symmetric, λ_il = λ_li, as the M-step derivation
//! of §5.3 assumes; near the ends it is only approximately so.)
//! [`Boundary::UniformRemainder`] keeps λ symmetric instead and gives the
//! missing mass to the uniform distribution. A row with no neighbour at all (a
//! sequence of one window) gets the uniform distribution 1/k as its neighbour
//! mixture either way, which makes its s and q equal to its π and p. (How the
//! M-step treats the uniform part is in the `mrf_em` docs.)

use rayon::prelude::*;

use crate::error::{ClusterError, check_sequences, invalid};
use crate::par::CHUNK_ROWS;

/// Shape of the neighbour weights λ_o, o ∈ {−h..h}∖{0} (§6.3.1; the thesis
/// found no significant differences and reports the Gaussian).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum NeighbourKernel {
    /// exp(−o²/(2σ²)) with σ = S/2 = h (A30, default).
    #[default]
    Gaussian,
    /// exp(−o²/(2σ²)) with σ = S/4 = h/2: "half of the neighbour set size"
    /// read with S as the count on one side.
    GaussianNarrow,
    /// Equal weights.
    Box,
    /// Linear decay, h + 1 − |o|.
    Tent,
}

impl NeighbourKernel {
    /// Unnormalised weight of offset `o` (1 ≤ |o| ≤ h).
    fn weight(self, o: usize, h: usize) -> f64 {
        match self {
            NeighbourKernel::Gaussian | NeighbourKernel::GaussianNarrow => {
                let sigma = if self == NeighbourKernel::Gaussian {
                    h as f64
                } else {
                    0.5 * h as f64
                };
                (-((o * o) as f64) / (2.0 * sigma * sigma)).exp()
            }
            NeighbourKernel::Box => 1.0,
            NeighbourKernel::Tent => (h + 1 - o) as f64,
        }
    }
}

/// What happens to the taps that fall outside a sequence (A31).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Boundary {
    /// Drop them and renormalise the rest (default).
    #[default]
    Renormalise,
    /// Keep the interior weights (λ stays symmetric) and mix the uniform
    /// distribution with the missing weight.
    UniformRemainder,
}

/// The normalised interior kernel for S neighbours: `S + 1` taps for offsets
/// −h..=h, the centre one 0, summing to 1. Errors if S is 0 or odd.
pub fn neighbour_kernel(
    neighbours: usize,
    kernel: NeighbourKernel,
) -> Result<Vec<f64>, ClusterError> {
    let mixer = NeighbourMixer::new(neighbours, kernel, &[neighbours + 1])?;
    let h = neighbours / 2;
    let mut taps = vec![0.0; neighbours + 1];
    for (l, w) in mixer.weights_at(h) {
        taps[l] = w;
    }
    Ok(taps)
}

/// Neighbour mixing over a set of time-ordered sequences, planned once.
#[derive(Debug, Clone, PartialEq)]
pub struct NeighbourMixer {
    h: usize,
    /// Unnormalised tap weights w_1..w_h (index 0 unused, 0).
    taps: Vec<f64>,
    /// prefix[m] = Σ_{o=1}^{m} w_o, m = 0..=h.
    prefix: Vec<f64>,
    /// Sequence starts, then n.
    bounds: Vec<usize>,
    boundary: Boundary,
}

impl NeighbourMixer {
    /// S neighbours (even, ≥ 2) of the given kernel over sequences of the given
    /// lengths (each ≥ 1), which partition the rows in order; renormalised at
    /// the sequence ends.
    pub fn new(
        neighbours: usize,
        kernel: NeighbourKernel,
        sequence_lengths: &[usize],
    ) -> Result<Self, ClusterError> {
        Self::with_boundary(neighbours, kernel, Boundary::Renormalise, sequence_lengths)
    }

    /// [`NeighbourMixer::new`] with a choice of [`Boundary`].
    pub fn with_boundary(
        neighbours: usize,
        kernel: NeighbourKernel,
        boundary: Boundary,
        sequence_lengths: &[usize],
    ) -> Result<Self, ClusterError> {
        if neighbours == 0 || !neighbours.is_multiple_of(2) {
            return Err(invalid(
                "neighbours",
                neighbours,
                "S counts both sides and must be even and ≥ 2 here",
            ));
        }
        let n: usize = sequence_lengths.iter().sum();
        check_sequences(sequence_lengths, n)?;
        let h = neighbours / 2;
        let mut taps = vec![0.0; h + 1];
        let mut prefix = vec![0.0; h + 1];
        for o in 1..=h {
            taps[o] = kernel.weight(o, h);
            prefix[o] = prefix[o - 1] + taps[o];
        }
        let mut bounds = Vec::with_capacity(sequence_lengths.len() + 1);
        let mut at = 0;
        for &l in sequence_lengths {
            bounds.push(at);
            at += l;
        }
        bounds.push(at);
        Ok(Self {
            h,
            taps,
            prefix,
            bounds,
            boundary,
        })
    }

    /// Number of rows n.
    pub fn len(&self) -> usize {
        self.bounds.last().copied().unwrap_or(0)
    }

    /// `true` if there are no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The neighbours of row i and their weights λ_il, in row order; they sum
    /// to 1 except with [`Boundary::UniformRemainder`] near a sequence end, where
    /// the uniform distribution has the rest. Empty for a row without
    /// neighbours.
    ///
    /// # Panics
    /// If `i ≥ n` (a caller bug).
    pub fn weights_at(&self, i: usize) -> Vec<(usize, f64)> {
        assert!(i < self.len(), "row {i} of {}", self.len());
        let s = self.bounds.partition_point(|&b| b <= i) - 1;
        let (a, b) = (self.bounds[s], self.bounds[s + 1]);
        let (left, right) = (self.h.min(i - a), self.h.min(b - 1 - i));
        let norm = match self.boundary {
            Boundary::Renormalise => self.prefix[left] + self.prefix[right],
            Boundary::UniformRemainder => 2.0 * self.prefix[self.h],
        };
        let mut out = Vec::with_capacity(left + right);
        for o in (1..=left).rev() {
            out.push((i - o, self.taps[o] / norm));
        }
        for o in 1..=right {
            out.push((i + o, self.taps[o] / norm));
        }
        out
    }

    /// z_N into `out`: row i of `out` is Σ_l λ_il · (row l of `z`), both
    /// row-major `n × k`. Parallel over rows.
    ///
    /// # Panics
    /// If `z` or `out` is not `n × k` (a caller bug).
    pub fn mix(&self, z: &[f64], k: usize, out: &mut [f64]) {
        let n = self.len();
        assert!(z.len() == n * k && out.len() == n * k, "mix: shapes");
        self.rows(out, k, || (), |_, t, o| t.mix_into::<0>(z, k, o));
    }

    /// Index into `bounds` of the sequence holding `row`.
    fn sequence_of(&self, row: usize) -> usize {
        self.bounds.partition_point(|&b| b <= row) - 1
    }

    /// Calls `f(acc, taps of row i, row i of out)` for every row, in parallel
    /// over fixed chunks of rows with one accumulator per chunk (from `init`);
    /// returns the accumulators in chunk order, so that callers reduce them
    /// deterministically. `out` is row-major with k columns.
    pub(crate) fn rows<A, I, F>(&self, out: &mut [f64], k: usize, init: I, f: F) -> Vec<A>
    where
        A: Send,
        I: Fn() -> A + Sync,
        F: Fn(&mut A, &RowTaps<'_>, &mut [f64]) + Sync,
    {
        out.par_chunks_mut(CHUNK_ROWS * k)
            .enumerate()
            .map(|(c, os)| {
                let mut acc = init();
                self.chunk_taps(c * CHUNK_ROWS, os.len() / k, |r, t| {
                    f(&mut acc, t, &mut os[r * k..(r + 1) * k]);
                });
                acc
            })
            .collect()
    }

    /// [`NeighbourMixer::rows`] with two outputs of k columns each.
    pub(crate) fn rows2<A, I, F>(
        &self,
        out1: &mut [f64],
        out2: &mut [f64],
        k: usize,
        init: I,
        f: F,
    ) -> Vec<A>
    where
        A: Send,
        I: Fn() -> A + Sync,
        F: Fn(&mut A, &RowTaps<'_>, &mut [f64], &mut [f64]) + Sync,
    {
        out1.par_chunks_mut(CHUNK_ROWS * k)
            .zip(out2.par_chunks_mut(CHUNK_ROWS * k))
            .enumerate()
            .map(|(c, (o1, o2))| {
                let mut acc = init();
                self.chunk_taps(c * CHUNK_ROWS, o1.len() / k, |r, t| {
                    f(
                        &mut acc,
                        t,
                        &mut o1[r * k..(r + 1) * k],
                        &mut o2[r * k..(r + 1) * k],
                    );
                });
                acc
            })
            .collect()
    }

    /// The taps of rows `first..first + len`, in order.
    fn chunk_taps(&self, first: usize, len: usize, mut f: impl FnMut(usize, &RowTaps<'_>)) {
        let h = self.h;
        let interior_inv = 1.0 / (2.0 * self.prefix[h]);
        let mut s = self.sequence_of(first);
        for r in 0..len {
            let i = first + r;
            while self.bounds[s + 1] <= i {
                s += 1;
            }
            let (a, b) = (self.bounds[s], self.bounds[s + 1]);
            let (left, right) = (h.min(i - a), h.min(b - 1 - i));
            let interior = left == h && right == h;
            let (inv, rest) = if interior {
                (interior_inv, 0.0)
            } else if left + right == 0 {
                (0.0, 1.0)
            } else {
                match self.boundary {
                    Boundary::Renormalise => (1.0 / (self.prefix[left] + self.prefix[right]), 0.0),
                    Boundary::UniformRemainder => (
                        interior_inv,
                        1.0 - (self.prefix[left] + self.prefix[right]) * interior_inv,
                    ),
                }
            };
            f(
                r,
                &RowTaps {
                    i,
                    left,
                    right,
                    inv,
                    rest,
                    taps: &self.taps,
                },
            );
        }
    }
}

/// The neighbour taps of one row: `left` and `right` in-range offsets, the
/// scale `inv` of their weights and the weight `rest` of the uniform
/// distribution (0 unless [`Boundary::UniformRemainder`] or no neighbours).
pub(crate) struct RowTaps<'a> {
    /// The row.
    pub(crate) i: usize,
    left: usize,
    right: usize,
    inv: f64,
    rest: f64,
    taps: &'a [f64],
}

impl RowTaps<'_> {
    /// The weight δ_i of the uniform distribution in this row's mixture: 1 for
    /// a row without neighbours, the missing tap weight near a sequence end with
    /// [`Boundary::UniformRemainder`], 0 otherwise.
    #[inline]
    pub(crate) fn uniform_weight(&self) -> f64 {
        self.rest
    }

    /// `out` ← z_{N_i} (length k; uniform 1/k for a row without neighbours).
    /// `K` is k when it is known at compile time (the loops then unroll), or 0.
    #[inline]
    pub(crate) fn mix_into<const K: usize>(&self, z: &[f64], k: usize, out: &mut [f64]) {
        let k = if K > 0 { K } else { k };
        self.mix_neighbours::<K>(z, k, out);
        if self.rest > 0.0 {
            let u = self.rest / k as f64;
            out[..k].iter_mut().for_each(|v| *v += u);
        }
    }

    /// `out` ← Σ_l λ_il z_l over the actual neighbours only (no uniform part;
    /// zeros for a row without neighbours).
    #[inline]
    pub(crate) fn mix_neighbours<const K: usize>(&self, z: &[f64], k: usize, out: &mut [f64]) {
        let k = if K > 0 { K } else { k };
        let out = &mut out[..k];
        let i = self.i;
        out.iter_mut().for_each(|v| *v = 0.0);
        if self.left + self.right == 0 {
            return;
        }
        for t in 1..=self.left {
            let w = self.taps[t];
            let zr = &z[(i - t) * k..(i - t) * k + k];
            for j in 0..k {
                out[j] += w * zr[j];
            }
        }
        for t in 1..=self.right {
            let w = self.taps[t];
            let zr = &z[(i + t) * k..(i + t) * k + k];
            for j in 0..k {
                out[j] += w * zr[j];
            }
        }
        let inv = self.inv;
        out.iter_mut().for_each(|v| *v *= inv);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use terrain_math::CheckError;

    #[test]
    fn gaussian_taps_by_hand() {
        // S = 4, h = 2, σ = 2: w1 = e^{-1/8}, w2 = e^{-1/2}.
        let k = neighbour_kernel(4, NeighbourKernel::Gaussian).unwrap();
        let (w1, w2) = ((-0.125f64).exp(), (-0.5f64).exp());
        let z = 2.0 * (w1 + w2);
        let want = [w2 / z, w1 / z, 0.0, w1 / z, w2 / z];
        for (a, b) in k.iter().zip(want) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(
            neighbour_kernel(2, NeighbourKernel::Gaussian).unwrap(),
            vec![0.5, 0.0, 0.5]
        );
        assert_eq!(
            neighbour_kernel(4, NeighbourKernel::Tent).unwrap(),
            vec![1.0 / 6.0, 2.0 / 6.0, 0.0, 2.0 / 6.0, 1.0 / 6.0]
        );
        assert_eq!(
            neighbour_kernel(2, NeighbourKernel::Box).unwrap(),
            vec![0.5, 0.0, 0.5]
        );
    }

    #[test]
    fn narrow_gaussian_and_uniform_remainder() {
        // S = 4, σ = 1: w1 = e^{-1/2}, w2 = e^{-2}.
        let k = neighbour_kernel(4, NeighbourKernel::GaussianNarrow).unwrap();
        let (w1, w2) = ((-0.5f64).exp(), (-2.0f64).exp());
        assert!((k[3] - w1 / (2.0 * (w1 + w2))).abs() < 1e-15);
        let m = NeighbourMixer::with_boundary(
            4,
            NeighbourKernel::Gaussian,
            Boundary::UniformRemainder,
            &[6, 1],
        )
        .unwrap();
        // Symmetric weights; rows sum to 1 with the uniform remainder.
        for i in 0..7 {
            for (l, w) in m.weights_at(i) {
                let back = m.weights_at(l).into_iter().find(|p| p.0 == i).unwrap().1;
                assert_eq!(w, back);
            }
        }
        let z: Vec<f64> = (0..14)
            .map(|v| if v % 2 == 0 { 0.9 } else { 0.1 })
            .collect();
        let mut out = vec![0.0; 14];
        m.mix(&z, 2, &mut out);
        for r in out.chunks(2) {
            assert!((r[0] + r[1] - 1.0).abs() < 1e-15);
        }
        let w0: f64 = m.weights_at(0).iter().map(|p| p.1).sum();
        assert!((out[0] - (0.9 * w0 + 0.5 * (1.0 - w0))).abs() < 1e-15);
        assert_eq!(&out[12..14], &[0.5, 0.5]);
    }

    #[test]
    fn odd_or_zero_sizes_are_rejected() {
        for s in [0, 3] {
            assert!(matches!(
                NeighbourMixer::new(s, NeighbourKernel::Gaussian, &[5]),
                Err(ClusterError::Check(CheckError::InvalidParam {
                    field: "neighbours",
                    ..
                }))
            ));
        }
        assert!(NeighbourMixer::new(2, NeighbourKernel::Gaussian, &[0, 3]).is_err());
    }

    #[test]
    fn mix_matches_the_weights_and_stops_at_sequence_ends() {
        let lens = [5, 1, 7];
        let m = NeighbourMixer::new(4, NeighbourKernel::Gaussian, &lens).unwrap();
        let n = 13;
        let k = 2;
        let z: Vec<f64> = (0..n * k).map(|v| (v as f64 * 0.37).sin().abs()).collect();
        let mut out = vec![0.0; n * k];
        m.mix(&z, k, &mut out);
        for i in 0..n {
            let w = m.weights_at(i);
            if i == 5 {
                assert!(w.is_empty());
                assert_eq!(&out[10..12], &[0.5, 0.5]);
                continue;
            }
            assert!((w.iter().map(|p| p.1).sum::<f64>() - 1.0).abs() < 1e-15);
            let seq = |r: usize| usize::from(r >= 5) + usize::from(r >= 6);
            assert!(w.iter().all(|&(l, _)| seq(l) == seq(i) && l != i));
            for j in 0..k {
                let want: f64 = w.iter().map(|&(l, wl)| wl * z[l * k + j]).sum();
                assert!((out[i * k + j] - want).abs() < 1e-15);
            }
        }
        // Row 0: only right taps, renormalised.
        let w = m.weights_at(0);
        let (w1, w2) = ((-0.125f64).exp(), (-0.5f64).exp());
        assert_eq!(w.len(), 2);
        assert!((w[0].1 - w1 / (w1 + w2)).abs() < 1e-15);
    }
}
