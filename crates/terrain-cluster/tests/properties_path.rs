/// A time-ordered path: `classes` Gaussian-ish classes (hash noise) in patches
/// of `dwell` windows, `d` features.
fn path(n: usize, d: usize, classes: usize, dwell: usize, spread: f64, seed: u64) -> Vec<f64> {
    let mut x = Vec::with_capacity(n * d);
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..n {
        let c = (i / dwell.max(1)) % classes.max(1);
        for j in 0..d {
            // Irwin–Hall(4): roughly normal, variance 1/3 · spread².
            let z = (0..4).map(|_| uniform()).sum::<f64>() - 2.0;
            x.push(((c * 3 + j) % 4) as f64 * 1.5 + spread * z);
        }
    }
    x
}

