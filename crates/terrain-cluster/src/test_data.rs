//! Deterministic pseudo-random test data shared by the unit tests (no RNG
//! crate, so that a fixture's numbers never move with a dependency).

/// `len` uniforms in [0, 1) from a 64-bit LCG (Knuth's MMIX constants),
/// 53-bit mantissas.
pub(crate) fn lcg(seed: u64, len: usize) -> Vec<f64> {
    let mut s = seed;
    (0..len)
        .map(|_| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        })
        .collect()
}
