#![allow(clippy::unwrap_used, clippy::expect_used)]
use terrain_cluster::*;
include!("properties_path.rs");
#[test]
fn probe() {
    let mut worst_first = 0.0f64; let mut worst_later = 0.0f64; let mut worst_later_incoh = 0.0f64;
    let mut count = 0; let mut drops_later = 0; let mut total_later = 0;
    for seed in 0..400u64 {
        let n = 60 + (seed as usize * 37) % 300;
        let d = 1 + (seed as usize) % 4;
        let k = 2 + (seed as usize / 3) % 3;
        let dwell = 2 + (seed as usize * 13) % 80;
        let s = [2usize, 4, 8, 16][(seed as usize / 7) % 4];
        let spread = 0.3 + ((seed * 7919) % 100) as f64 / 80.0;
        let x = path(n, d, k, dwell, spread, seed);
        let Ok(g) = GmmEm::fit(&x, d, &GmmEmParams { seed, ..GmmEmParams::new(k) }) else { continue };
        let Ok(m) = MrfEm::fit(&x, d, &[n], &g.model, &MrfEmParams { tol: 0.0, max_iter: 60, ..MrfEmParams::new(s) }) else { continue };
        count += 1;
        for (t, w) in m.objective.windows(2).enumerate() {
            let rel = (w[0] - w[1]) / w[0].abs();
            if t == 0 { worst_first = worst_first.max(rel); }
            else { total_later += 1; if rel > 0.0 { drops_later += 1; }
                if dwell >= 2 * s { worst_later = worst_later.max(rel) } else { worst_later_incoh = worst_later_incoh.max(rel) } }
        }
    }
    eprintln!("runs {count}: worst first {worst_first:e}, later coherent {worst_later:e}, later incoherent {worst_later_incoh:e}, later drops {drops_later}/{total_later}");
}
