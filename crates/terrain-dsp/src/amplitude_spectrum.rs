//! DFT amplitude spectrum, DAS (ALGORITHMS.md §1.3).
//!
//! `c_n = |G_n|` with `G_n = Σ_{k=0}^{M−1} g_k·exp(−i2πkn/M)` for `n = 0..M/2`
//! (exclusive): the DC bin is kept, the Nyquist bin is dropped, there is no 1/M
//! scaling and no window. For M = 128 this is exactly
//! `abs(numpy.fft.rfft(g)[:64])`; bin `n` is centred on `n·fs/M` Hz (0.78125 Hz
//! per bin at 100 Hz). The printed "power spectrum" is an amplitude (E2).

use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};

use crate::error::{DspError, check_len, invalid};

/// A planned amplitude spectrum for windows of one length.
///
/// Planning allocates the FFT and its scratch once; [`AmplitudeSpectrum::compute`]
/// does not allocate.
#[derive(Clone)]
pub struct AmplitudeSpectrum {
    fft: Arc<dyn RealToComplex<f64>>,
    input: Vec<f64>,
    spectrum: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for AmplitudeSpectrum {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AmplitudeSpectrum")
            .field("window", &self.input.len())
            .field("bins", &self.bins())
            .finish()
    }
}

impl AmplitudeSpectrum {
    /// Plans the spectrum of `window`-sample windows (even, at least 2).
    pub fn new(window: usize) -> Result<Self, DspError> {
        if window < 2 || !window.is_multiple_of(2) {
            return Err(invalid("window", window, "must be even and at least 2"));
        }
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(window);
        let spectrum = fft.make_output_vec();
        let scratch = fft.make_scratch_vec();
        Ok(AmplitudeSpectrum {
            input: vec![0.0; window],
            spectrum,
            scratch,
            fft,
        })
    }

    /// The window length it was planned for, M.
    pub fn window(&self) -> usize {
        self.input.len()
    }

    /// Number of output bins, M/2 (Nyquist dropped).
    pub fn bins(&self) -> usize {
        self.input.len() / 2
    }

    /// Writes `|G_0| … |G_{M/2−1}|` of `window` into `out`.
    pub fn compute(&mut self, window: &[f64], out: &mut [f64]) -> Result<(), DspError> {
        check_len("window", window.len(), self.input.len())?;
        check_len("spectrum output", out.len(), self.bins())?;
        // realfft uses its input as scratch, so the caller's window is copied.
        self.input.copy_from_slice(window);
        self.fft
            .process_with_scratch(&mut self.input, &mut self.spectrum, &mut self.scratch)
            .map_err(|e| DspError::Fft(e.to_string()))?;
        for (o, c) in out.iter_mut().zip(&self.spectrum) {
            // Plain sqrt, not hypot: hypot's overflow guard costs 2–3× here and
            // only matters for amplitudes above 1e150, which no IMU produces.
            *o = (c.re * c.re + c.im * c.im).sqrt();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::oracle;
    use terrain_math::CheckError;

    fn signal(n: usize, seed: u64) -> Vec<f64> {
        // A small LCG keeps the test free of RNG crates; values in [-5, 15).
        let mut s = seed;
        (0..n)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 11) as f64 / (1u64 << 53) as f64) * 20.0 - 5.0
            })
            .collect()
    }

    #[test]
    fn matches_naive_dft() {
        for &n in &[2usize, 8, 64, 128, 256] {
            let mut das = AmplitudeSpectrum::new(n).unwrap();
            for seed in 0..5 {
                let x = signal(n, seed);
                let mut fast = vec![0.0; n / 2];
                das.compute(&x, &mut fast).unwrap();
                let slow = oracle::amplitude_spectrum(&x);
                let tol = oracle::dft_tolerance(&x);
                for (k, (a, b)) in fast.iter().zip(&slow).enumerate() {
                    assert!(
                        (a - b).abs() <= tol,
                        "n={n} bin {k}: {a} vs {b} (tol {tol})"
                    );
                }
            }
        }
    }

    #[test]
    fn constant_signal_has_only_dc() {
        let mut das = AmplitudeSpectrum::new(128).unwrap();
        let mut out = vec![0.0; 64];
        das.compute(&[9.81; 128], &mut out).unwrap();
        assert!((out[0] - 9.81 * 128.0).abs() < 1e-9);
        assert!(out[1..].iter().all(|v| v.abs() < 1e-9));
    }

    #[test]
    fn lengths_are_checked() {
        assert!(AmplitudeSpectrum::new(127).is_err());
        assert!(AmplitudeSpectrum::new(0).is_err());
        let mut das = AmplitudeSpectrum::new(128).unwrap();
        let mut out = vec![0.0; 64];
        assert_eq!(
            das.compute(&[0.0; 100], &mut out),
            Err(DspError::Check(CheckError::Length {
                what: "window",
                got: 100,
                expected: 128
            }))
        );
        let mut short = vec![0.0; 63];
        assert!(das.compute(&[0.0; 128], &mut short).is_err());
    }
}
