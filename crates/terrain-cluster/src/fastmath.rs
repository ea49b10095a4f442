//! Two scalar kernels of the EM inner loops, each checked against `std`.
//!
//! An E-step over n·k entries is dominated by `exp` (≈ 8 ns per call with the
//! system libm on the bench machine), and the MRF objective by one `ln` per row
//! and step. [`exp_nonpositive`] is a branch-free degree-13 polynomial after
//! the usual 2^k range reduction (inlined, so rows of k entries pipeline), and
//! [`LogSum`] adds logarithms by multiplying mantissas and adding exponents,
//! one `ln` per chunk of rows. Both agree with `std` to a few ulp (tests).
//!
//! terrain-filter's SVM kernel has an `exp_nonpositive` of its own, and the two
//! stay apart on purpose: that one is a degree-11 minimax polynomial that
//! clamps below −708 to e^−708, this one a degree-13 Taylor polynomial that
//! returns 0 there (the 1e−300 floor of §0). They differ in the last bits, and
//! the SVM probabilities and the EM responsibilities are each pinned to their
//! own (fixtures, docs/results), so one shared function would move numbers.

/// ln 2 = LN2_HI + LN2_LO, the high part with 20 trailing zero bits (fdlibm).
const LN2_HI: f64 = 0.693_147_180_369_123_8;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// 1.5·2^52: adding and subtracting it rounds to the nearest integer.
const ROUND: f64 = 6_755_399_441_055_744.0;

/// Below this, [`exp_nonpositive`] returns 0 (e^−708 ≈ 3e−308, under the
/// 1e−300 probability floor of §0).
pub(crate) const EXP_CUTOFF: f64 = -708.0;

/// e^x for x ≤ 0: |error| ≤ 2 ulp on [−708, 0]; 0 below −708 (and for −∞);
/// NaN for NaN. Branch-free apart from a select, so loops over slices vectorise.
#[inline]
pub(crate) fn exp_nonpositive(x: f64) -> f64 {
    // Clamp first so that the bit tricks below stay in range; select after.
    let xc = x.max(EXP_CUTOFF);
    // x = k·ln2 + r, |r| ≤ ln2/2 (Cody–Waite with a two-part ln2).
    // t = 1.5·2^52 + k exactly, so t's low mantissa bits hold k (two's
    // complement) and t − 1.5·2^52 = k; integer work stays in 64-bit lanes.
    let t = xc * LOG2_E + ROUND;
    let kf = t - ROUND;
    let r = (xc - kf * LN2_HI) - kf * LN2_LO;
    // Taylor to r^13 / 13!: the remainder is < 4e-18 for |r| ≤ 0.3466.
    let mut p = 1.0 / 6_227_020_800.0;
    p = p * r + 1.0 / 479_001_600.0;
    p = p * r + 1.0 / 39_916_800.0;
    p = p * r + 1.0 / 3_628_800.0;
    p = p * r + 1.0 / 362_880.0;
    p = p * r + 1.0 / 40_320.0;
    p = p * r + 1.0 / 5_040.0;
    p = p * r + 1.0 / 720.0;
    p = p * r + 1.0 / 120.0;
    p = p * r + 1.0 / 24.0;
    p = p * r + 1.0 / 6.0;
    p = p * r + 0.5;
    p = p * r + 1.0;
    p = p * r + 1.0;
    // 2^k for k ∈ [−1022, 0]: a normal number built from its exponent bits;
    // the shift drops the 1.5·2^52 part (2^51 ≡ 0 mod 2^12).
    let e = p * f64::from_bits(t.to_bits().wrapping_add(1023) << 52);
    if x < EXP_CUTOFF {
        0.0
    } else if x.is_nan() {
        x
    } else {
        e
    }
}

/// `v ← exp(v)` for every (non-positive) entry, [`exp_nonpositive`].
#[inline]
pub(crate) fn exp_in_place(v: &mut [f64]) {
    for x in v.iter_mut() {
        *x = exp_nonpositive(*x);
    }
}

/// Σ ln z_i over positive normal z_i, as ln(Π mantissas) + (Σ exponents)·ln 2.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LogSum {
    mantissa: f64,
    exponent: i64,
}

impl LogSum {
    pub(crate) fn new() -> Self {
        Self {
            mantissa: 1.0,
            exponent: 0,
        }
    }

    /// Adds ln z; z must be a positive normal number (callers floor at 1e-300).
    #[inline]
    pub(crate) fn add(&mut self, z: f64) {
        let m = self.mantissa * z;
        let bits = m.to_bits();
        self.exponent += ((bits >> 52) & 0x7ff) as i64 - 1023;
        self.mantissa = f64::from_bits((bits & !(0x7ff << 52)) | (1023 << 52));
    }

    /// The sum of the logarithms added.
    pub(crate) fn value(self) -> f64 {
        self.mantissa.ln() + self.exponent as f64 * std::f64::consts::LN_2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_matches_std_within_two_ulp() {
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let x = -(i as f64) * 0.003_54;
            let (a, b) = (exp_nonpositive(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        for x in [
            0.0,
            -0.0,
            -1e-300,
            -0.346_573_590_279_972_65,
            -0.346_573_590_279_972_7,
            -707.9,
        ] {
            let (a, b) = (exp_nonpositive(x), x.exp());
            worst = worst.max(((a - b) / b).abs());
        }
        assert!(worst <= 2.0 * f64::EPSILON, "{worst:e}");
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp_nonpositive(-708.5), 0.0);
        assert_eq!(exp_nonpositive(-1e300), 0.0);
        let mut v = [0.0, -1.0, f64::NEG_INFINITY];
        exp_in_place(&mut v);
        assert_eq!(v[2], 0.0);
        assert!((v[1] - (-1.0f64).exp()).abs() < 1e-16);
        assert!(exp_nonpositive(f64::NAN).is_nan());
        assert_eq!(exp_nonpositive(0.0), 1.0);
    }

    #[test]
    fn log_sum_matches_the_sum_of_logs() {
        let z: Vec<f64> = (0..10_000)
            .map(|i| 1e-300f64.max(((i as f64) * 0.77).sin().abs().powi(3)))
            .collect();
        let mut s = LogSum::new();
        z.iter().for_each(|&v| s.add(v));
        let want: f64 = z.iter().map(|v| v.ln()).sum();
        assert!(
            (s.value() - want).abs() <= 1e-12 * want.abs(),
            "{} vs {want}",
            s.value()
        );
        assert_eq!(LogSum::new().value(), 0.0);
    }
}
