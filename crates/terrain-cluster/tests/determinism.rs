#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Same input → same clustering, bit for bit: the deterministic
//! initialisations (PCA, PCA-kmeans, PCA-GMM, PCA-MRF; KKZ k-means) whatever
//! the seed, the seeded ones given the seed, and every result whatever the
//! number of rayon threads (reductions run over fixed row chunks).

use terrain_cluster::{
    GmmEm, GmmEmParams, Init, InitParams, InitialModel, KMeans, KMeansInit, KMeansParams, MrfEm,
    MrfEmParams, NeighbourSize, NeighbourSizeParams,
};

/// 3 classes in patches, 3 features, 2300 windows (two parallel chunks),
/// with a few far outliers.
fn data() -> (Vec<f64>, Vec<usize>) {
    let n = 2300;
    let mut x = Vec::with_capacity(3 * n);
    for i in 0..n {
        let c = ((i / 37) * 7 / 3) % 3;
        let t = i as f64;
        let noise = [
            (t * 1.618).sin(),
            (t * 2.71).cos(),
            (t * 0.577).sin() * (t * 0.1).cos(),
        ];
        for (j, e) in noise.iter().enumerate() {
            x.push(((c + j) % 3) as f64 * 2.0 + 0.9 * e);
        }
        if i % 997 == 0 {
            let l = x.len();
            x[l - 1] += 40.0;
        }
    }
    (x, vec![1800, 1, 499])
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

#[test]
fn deterministic_inits_ignore_the_seed_and_the_thread_count() {
    let (x, seqs) = data();
    for init in [Init::Pca, Init::PcaKMeans, Init::PcaGmm, Init::PcaMrf] {
        assert!(init.is_deterministic());
        let p = InitParams::new(3, init);
        let a = InitialModel::fit(&x, 3, &seqs, &p).unwrap();
        let b = InitialModel::fit(
            &x,
            3,
            &seqs,
            &InitParams {
                seed: 12345,
                ..p.clone()
            },
        )
        .unwrap();
        let c = in_pool(1, || InitialModel::fit(&x, 3, &seqs, &p).unwrap());
        assert_eq!(a, b, "{init:?}: seed");
        assert_eq!(a, c, "{init:?}: threads");
        let pddp = a.pddp.as_ref().unwrap();
        assert!(pddp.outliers.as_ref().unwrap().count() > 0, "{init:?}");
    }
    for init in [Init::Random, Init::KMeans] {
        assert!(!init.is_deterministic());
        let p = InitParams::new(3, init);
        let a = InitialModel::fit(&x, 3, &seqs, &p).unwrap();
        let c = in_pool(1, || InitialModel::fit(&x, 3, &seqs, &p).unwrap());
        assert_eq!(a, c, "{init:?}");
        assert_ne!(
            a,
            InitialModel::fit(&x, 3, &seqs, &InitParams { seed: 9, ..p }).unwrap()
        );
    }
}

#[test]
fn the_whole_pipeline_is_bit_for_bit_reproducible() {
    let (x, seqs) = data();
    let run = || {
        let init = InitialModel::fit(&x, 3, &seqs, &InitParams::new(3, Init::PcaMrf)).unwrap();
        let gmm = GmmEm::fit(&x, 3, &GmmEmParams::from_model(init.model)).unwrap();
        let size = NeighbourSize::estimate(
            &x,
            3,
            &seqs,
            &NeighbourSizeParams {
                kmeans_init: KMeansInit::Kkz,
                ..NeighbourSizeParams::new(3)
            },
        )
        .unwrap();
        let mrf = MrfEm::fit(&x, 3, &seqs, &gmm.model, &MrfEmParams::new(size.size)).unwrap();
        (gmm, size, mrf)
    };
    let a = run();
    let b = in_pool(1, run);
    let c = in_pool(3, run);
    assert_eq!(a, b);
    assert_eq!(a, c);
    assert!(a.1.size >= 2, "{}", a.1.mean);
}

#[test]
fn kkz_kmeans_is_deterministic_and_random_kmeans_is_seeded() {
    let (x, _) = data();
    let kkz = KMeansParams::new(4).with_init(KMeansInit::Kkz);
    assert_eq!(
        KMeans::fit(&x, 3, &kkz).unwrap(),
        in_pool(1, || KMeans::fit(&x, 3, &kkz).unwrap())
    );
    let r = KMeansParams {
        restarts: 4,
        seed: 3,
        ..KMeansParams::new(4)
    };
    assert_eq!(
        KMeans::fit(&x, 3, &r).unwrap(),
        in_pool(2, || KMeans::fit(&x, 3, &r).unwrap())
    );
}
