//! The one log-space helper for probabilities (STYLE.md §9): every posterior in
//! the workspace is normalised through these, so that no mixture or classifier
//! overflows `exp` on its own terms.

/// Floor for probabilities before a log (ALGORITHMS.md §0): `ln(1e-300)` is
/// finite, `ln(0)` is not.
pub const PROB_FLOOR: f64 = 1e-300;

/// `ln Σ exp(v)`, stable for any finite inputs; `-inf` for an empty slice or
/// when every value is `-inf`.
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if max == f64::NEG_INFINITY || max.is_nan() {
        return max;
    }
    if max == f64::INFINITY {
        return f64::INFINITY;
    }
    max + values.iter().map(|v| (v - max).exp()).sum::<f64>().ln()
}

/// Turns log-scores into probabilities in place (softmax) and returns the
/// log-normaliser `ln Σ exp(v)`. If every score is `-inf` (or the slice holds a
/// NaN), the result is uniform and the returned normaliser says so (`-inf` or
/// NaN), so callers can count the fault.
pub fn log_normalize(values: &mut [f64]) -> f64 {
    let z = log_sum_exp(values);
    if z.is_finite() {
        for v in values.iter_mut() {
            *v = (*v - z).exp();
        }
    } else {
        let u = 1.0 / values.len().max(1) as f64;
        values.iter_mut().for_each(|v| *v = u);
    }
    z
}

/// Scales non-negative weights in place to sum to 1 and returns their sum. A
/// zero, negative or non-finite sum gives the uniform distribution (and is
/// returned, so that callers can count it).
pub fn normalize(values: &mut [f64]) -> f64 {
    let s: f64 = values.iter().sum();
    if s.is_finite() && s > 0.0 {
        values.iter_mut().for_each(|v| *v /= s);
    } else {
        let u = 1.0 / values.len().max(1) as f64;
        values.iter_mut().for_each(|v| *v = u);
    }
    s
}

/// Index of the largest value; ties go to the lowest index (ALGORITHMS.md A2);
/// NaNs never win. 0 for an empty slice.
pub fn argmax(values: &[f64]) -> usize {
    let mut best = 0;
    for (i, v) in values.iter().enumerate() {
        if *v > values[best] || values[best].is_nan() && !v.is_nan() {
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_sum_exp_is_stable() {
        assert!((log_sum_exp(&[1000.0, 1000.0]) - (1000.0 + 2f64.ln())).abs() < 1e-12);
        assert!((log_sum_exp(&[-1000.0, -1000.0]) - (-1000.0 + 2f64.ln())).abs() < 1e-12);
        assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[f64::NEG_INFINITY; 3]), f64::NEG_INFINITY);
        assert_eq!(log_sum_exp(&[0.0, f64::INFINITY]), f64::INFINITY);
    }

    #[test]
    fn normalisers() {
        let mut v = [0.0, 1000.0, 1000.0];
        let z = log_normalize(&mut v);
        assert!(z.is_finite());
        // z carries the rounding of 1000 + ln 2: one ulp of 1000 is 1.1e-13.
        assert!((v[1] - 0.5).abs() < 2e-13 && v[0] < 1e-300);
        let mut v = [f64::NEG_INFINITY; 4];
        assert_eq!(log_normalize(&mut v), f64::NEG_INFINITY);
        assert_eq!(v, [0.25; 4]);
        let mut w = [1.0, 3.0];
        assert_eq!(normalize(&mut w), 4.0);
        assert_eq!(w, [0.25, 0.75]);
        let mut w = [0.0, 0.0];
        assert_eq!(normalize(&mut w), 0.0);
        assert_eq!(w, [0.5, 0.5]);
    }

    #[test]
    fn argmax_ties_and_nans() {
        assert_eq!(argmax(&[0.2, 0.4, 0.4]), 1);
        assert_eq!(argmax(&[f64::NAN, 0.1]), 1);
        assert_eq!(argmax(&[]), 0);
    }
}
