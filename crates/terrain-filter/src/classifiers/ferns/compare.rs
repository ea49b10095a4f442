//! The compare test `x_u < x_v` with random features `u ≠ v` (Özuysal et al.
//! 2010; the "compare" column of Table 5.1). It looks at no data.

use rand_chacha::ChaCha8Rng;

use super::test_bank::{LinearTest, below};

/// Draws `u ≠ v` uniformly among `d ≥ 2` features: the test `x_u − x_v < 0`,
/// which for finite values is exactly `x_u < x_v` (with gradual underflow a
/// difference of finite doubles is 0 only if they are equal).
pub(super) fn draw(rng: &mut ChaCha8Rng, d: usize) -> LinearTest {
    let u = below(rng, d);
    let mut v = below(rng, d - 1);
    if v >= u {
        v += 1;
    }
    LinearTest {
        features: vec![u as u32, v as u32],
        weights: vec![1.0, -1.0],
        bias: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;

    use super::*;

    #[test]
    fn features_differ_and_the_bit_is_x_u_below_x_v() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let mut seen = [[false; 3]; 3];
        for _ in 0..200 {
            let t = draw(&mut rng, 3);
            let (u, v) = (t.features[0] as usize, t.features[1] as usize);
            assert_ne!(u, v);
            seen[u][v] = true;
            for (a, b) in [
                (0.0, 1.0),
                (1.0, 0.0),
                (2.0, 2.0),
                (-0.0, 0.0),
                (1e-310, 2e-310),
            ] {
                let mut x = [5.0; 3];
                x[u] = a;
                x[v] = b;
                let z = [x[u], x[v]];
                assert_eq!(t.bit_restricted(&z), a < b, "{a} {b}");
            }
        }
        // All six ordered pairs occur.
        let pairs = (0..3)
            .flat_map(|u| (0..3).map(move |v| (u, v)))
            .filter(|&(u, v)| u != v && seen[u][v])
            .count();
        assert_eq!(pairs, 6);
    }
}
