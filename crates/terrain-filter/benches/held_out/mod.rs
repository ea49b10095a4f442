//! The held-out split the `classifiers` and `trees` benches time on: LB
//! features of the bundled BorealTC subset, training rows from 12 of the 15
//! runs and queries from the other 3 (every fifth run, starting at the third),
//! so no query is a training row; z-scored with the training statistics.

use std::path::Path;

use terrain_dsp::{Channel, FeatureConfig, FeatureKind, ZScore};
use terrain_eval::dataset::{Dataset, extract_windows, open};
use terrain_filter::TrainingSet;

/// Training and query rows of one framing and channel set.
pub struct Split {
    /// The hop the windows were framed with.
    pub hop: usize,
    pub d: usize,
    pub k: usize,
    pub train_x: Vec<f64>,
    pub train_y: Vec<u32>,
    pub train_g: Vec<u32>,
    pub test_x: Vec<f64>,
    pub test_y: Vec<u32>,
}

impl Split {
    pub fn training_set(&self) -> TrainingSet<'_> {
        TrainingSet::new(&self.train_x, self.d, &self.train_y, &self.train_g, self.k).unwrap()
    }

    /// The name suffix of a benchmark on this split: `hop9/n4712/d36`.
    pub fn tag(&self) -> String {
        format!("hop{}/n{}/d{}", self.hop, self.train_y.len(), self.d)
    }
}

/// `data/borealtc-mini`, the subset bundled with the repository.
pub fn bundled_subset() -> Dataset {
    let mini = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/borealtc-mini");
    open(&[mini]).unwrap()
}

fn held_out(run: u32) -> bool {
    run % 5 == 2
}

/// Frames `data` with `hop` (128-sample windows), takes the LB features of
/// `channels`, splits by run and z-scores both parts with the training
/// statistics.
pub fn split(data: &Dataset, channels: Vec<Channel>, hop: usize) -> Split {
    let config = FeatureConfig {
        channels,
        features: FeatureKind::Lb,
        hop,
        ..FeatureConfig::default()
    };
    let set = extract_windows(data, &config).unwrap();
    let d = set.dim();
    let y = set.labels().unwrap();
    let mut s = Split {
        hop,
        d,
        k: set.class_names.len(),
        train_x: Vec::new(),
        train_y: Vec::new(),
        train_g: Vec::new(),
        test_x: Vec::new(),
        test_y: Vec::new(),
    };
    for (i, (&label, &run)) in y.iter().zip(&set.run).enumerate() {
        if held_out(run) {
            s.test_x.extend_from_slice(set.row(i));
            s.test_y.push(label);
        } else {
            s.train_x.extend_from_slice(set.row(i));
            s.train_y.push(label);
            s.train_g.push(run);
        }
    }
    let z = ZScore::fit(&s.train_x, d).unwrap();
    z.transform(&mut s.train_x).unwrap();
    z.transform(&mut s.test_x).unwrap();
    s
}
