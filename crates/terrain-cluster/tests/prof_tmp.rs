#![allow(clippy::unwrap_used, clippy::expect_used)]
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::time::Instant;
use terrain_cluster::*;
use terrain_cluster::feature_selection::*;
fn normal(rng: &mut ChaCha8Rng) -> f64 { let u1: f64 = 1.0 - rng.random::<f64>(); let u2: f64 = rng.random(); (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos() }
#[test]
#[ignore]
fn prof() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for d in [6usize, 64] {
        let centres: Vec<Vec<f64>> = (0..5).map(|_| (0..d).map(|_| 1.5 * normal(&mut rng)).collect()).collect();
        let x: Vec<f64> = (0..3600).flat_map(|i| { let c = &centres[(i / 16) % 5]; c.iter().map(|m| m + normal(&mut rng)).collect::<Vec<f64>>() }).collect();
        let mut z = x.clone();
        terrain_dsp::ZScore::fit(&x, d).unwrap().transform(&mut z).unwrap();
        let seq = [3600];
        for k in [2usize, 5, 10] {
            let t = Instant::now();
            let o = OutlierRemoval::fit(&z, d, &OutlierParams::default()).unwrap();
            let t_out = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let init = InitialModel::fit(&z, d, &seq, &InitParams::new(k, Init::PcaMrf)).unwrap();
            let t_init = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let g = GmmEm::fit(&z, d, &GmmEmParams::from_model(init.model)).unwrap();
            let t_gmm = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let s = NeighbourSize::estimate(&z, d, &seq, &NeighbourSizeParams::new(k)).unwrap();
            let t_s = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let m = MrfEm::fit(&z, d, &seq, &g.model, &MrfEmParams::new(s.size)).unwrap();
            let t_mrf = t.elapsed().as_secs_f64();
            println!("d={d} k={k}: outliers {t_out:.3} init(incl. outliers) {t_init:.3} gmm {t_gmm:.3} ({} it) S {t_s:.3} (S={}) mrf {t_mrf:.3} ({} it); outl {}", g.iterations, s.size, m.iterations, o.outliers.iter().filter(|&&b| b).count());
            let t = Instant::now();
            let p = ClusteringPipeline::run(&x, d, &seq, &PipelineParams::new(k)).unwrap();
            println!("   pipeline {:.3}", t.elapsed().as_secs_f64());
            let t = Instant::now();
            let mi = KsgMutualInformation::new(KsgParams::default()).unwrap().per_column(&x, d, &p.labels).unwrap();
            println!("   ksg per column {:.4} ({})", t.elapsed().as_secs_f64(), mi.len());
        }
    }
}
