//! Reference implementations, written for clarity, against which the planned
//! fast paths are tested (STYLE.md §10). They allocate and are slow; never use
//! them on the streaming path.

/// Naive O(M²) DFT amplitudes `|G_n|`, `n = 0..M/2` (exclusive), straight from
/// the definition in ALGORITHMS.md §1.3.
pub fn amplitude_spectrum(x: &[f64]) -> Vec<f64> {
    let m = x.len();
    (0..m / 2)
        .map(|n| {
            let (mut re, mut im) = (0.0f64, 0.0f64);
            for (k, &g) in x.iter().enumerate() {
                // Reduce k·n mod M first so the angle stays small and exact.
                let phase = ((k * n) % m) as f64 / m as f64;
                let a = -2.0 * std::f64::consts::PI * phase;
                re += g * a.cos();
                im += g * a.sin();
            }
            re.hypot(im)
        })
        .collect()
}

/// An absolute error bound for comparing a fast and a naive DFT amplitude of `x`:
/// `(M + 8·⌈log₂M⌉)·ε·Σ|x|`. The naive sum of M terms of size ≤ |x_k| (each with a
/// rounded twiddle) errs by at most about `M·ε·Σ|x|`, a radix FFT by about
/// `⌈log₂M⌉` stages of a few roundings each; the sum of both worst cases is the
/// bound. Principled rather than tuned (STYLE.md §10).
pub fn dft_tolerance(x: &[f64]) -> f64 {
    let m = x.len().max(2) as f64;
    let l1: f64 = x.iter().map(|v| v.abs()).sum();
    (m + 8.0 * m.log2().ceil()) * f64::EPSILON * l1
}

/// LB from a DAS by the table of ALGORITHMS.md §1.4, for the 64-bin DAS.
pub fn log_binning_64(das: &[f64]) -> Vec<f64> {
    let groups: [&[usize]; 6] = [
        &[0],
        &[1],
        &[2, 3],
        &[4, 5, 6, 7],
        &[8, 9, 10, 11, 12, 13, 14, 15],
        &[
            16, 17, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27, 28, 29, 30, 31,
        ],
    ];
    groups
        .iter()
        .map(|g| g.iter().map(|&i| das[i]).sum::<f64>() / g.len() as f64)
        .collect()
}

/// Column mean and sd (ddof = 1, constant column → 1) the obvious way.
pub fn zscore_stats(rows: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let n = rows.len() as f64;
    let d = rows.first().map_or(0, Vec::len);
    let mean: Vec<f64> = (0..d)
        .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / n)
        .collect();
    let sd = (0..d)
        .map(|j| {
            let v = rows.iter().map(|r| (r[j] - mean[j]).powi(2)).sum::<f64>() / (n - 1.0);
            if v > 0.0 { v.sqrt() } else { 1.0 }
        })
        .collect();
    (mean, sd)
}
