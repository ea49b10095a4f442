//! Deterministic pseudo-random test data shared by the unit tests (no RNG
//! crate, so that a fixture's numbers never move with a dependency).

/// One step of the 64-bit LCG (Knuth's MMIX constants).
fn step(s: &mut u64) -> u64 {
    *s = s
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    *s
}

/// Uniforms in [0, 1) from the LCG started at `seed`, 53-bit mantissas, one
/// per call.
pub(crate) fn uniforms(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || (step(&mut s) >> 11) as f64 / (1u64 << 53) as f64
}

/// Uniforms in (0, 1) (the midpoints of the 2⁵³ cells, so `ln` is finite),
/// one per call.
pub(crate) fn open_uniforms(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || ((step(&mut s) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// Standard normals by Box–Muller (the cosine branch, two open uniforms per
/// value), one per call.
pub(crate) fn normals(seed: u64) -> impl FnMut() -> f64 {
    let mut u = open_uniforms(seed);
    move || {
        let a = u();
        let b = u();
        (-2.0 * a.ln()).sqrt() * (2.0 * std::f64::consts::PI * b).cos()
    }
}

/// `len` uniforms in [0, 1) ([`uniforms`]).
pub(crate) fn lcg(seed: u64, len: usize) -> Vec<f64> {
    let mut u = uniforms(seed);
    (0..len).map(|_| u()).collect()
}
