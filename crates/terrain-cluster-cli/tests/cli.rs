//! End-to-end runs of the `terrain-cluster` binary on the bundled BorealTC
//! subset (`data/borealtc-mini`: 15 runs, 503 windows): CSV and MCAP output,
//! MCAP and rosbag2 input, the JSON report, determinism, the other models,
//! and the errors. The Python tests need `pip install mcap==1.6.0
//! mcap-ros2-support==0.6.0 rosbags==0.11.9` (the README's test command) and
//! fail, never skip, without them.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;
use terrain_cluster::{
    GmmEm, GmmEmParams, Init, InitParams, InitialModel, MrfEm, MrfEmParams, NeighbourSize,
    NeighbourSizeParams,
};
use terrain_dsp::{Channel, FeatureConfig, FeatureKind, ZScore};
use terrain_eval::dataset::{WindowSet, extract_windows, open, read_imu_csv};
use terrain_log::{ClusterRecord, LogReader, LogWriter, LogWriterParams, ReadOptions};

use common::{fail, mini, scratch, succeed};

const PIP_INSTALL: &str = "pip install mcap==1.6.0 mcap-ros2-support==0.6.0 rosbags==0.11.9";

/// Four runs of four terrains whose file stems differ (so their run ids do).
fn four_runs() -> Vec<PathBuf> {
    [
        "ASPHALT/imu_00.csv",
        "FLOORING/imu_02.csv",
        "ICE/imu_03.csv",
        "SNOW/imu_16.csv",
    ]
    .iter()
    .map(|f| mini().join(f))
    .collect()
}

/// The CLI's default features (window 128, hop 100, 100 Hz, LB of az).
fn cli_features() -> FeatureConfig {
    FeatureConfig {
        window: 128,
        hop: 100,
        sample_rate_hz: 100.0,
        channels: Channel::parse_list("az").unwrap(),
        features: "lb".parse::<FeatureKind>().unwrap(),
        ..FeatureConfig::default()
    }
}

fn windows_of(inputs: &[PathBuf]) -> WindowSet {
    extract_windows(&open(inputs).unwrap(), &cli_features()).unwrap()
}

/// A cluster CSV: header, then one row per window.
struct Table {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

impl Table {
    fn read(path: &Path) -> Table {
        Table::parse(&std::fs::read_to_string(path).unwrap())
    }

    fn parse(text: &str) -> Table {
        let mut lines = text.lines();
        let header = lines.next().unwrap().split(',').map(String::from).collect();
        let rows: Vec<Vec<String>> = lines
            .map(|l| l.split(',').map(String::from).collect())
            .collect();
        Table { header, rows }
    }

    fn col(&self, name: &str) -> usize {
        self.header.iter().position(|h| h == name).unwrap()
    }

    fn u64s(&self, name: &str) -> Vec<u64> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c].parse().unwrap()).collect()
    }

    fn strings(&self, name: &str) -> Vec<String> {
        let c = self.col(name);
        self.rows.iter().map(|r| r[c].clone()).collect()
    }

    /// The q_0..q_{k-1} columns of every row.
    fn posteriors(&self, k: usize) -> Vec<Vec<f64>> {
        let first = self.col("q_0");
        self.rows
            .iter()
            .map(|r| {
                r[first..first + k]
                    .iter()
                    .map(|v| v.parse().unwrap())
                    .collect()
            })
            .collect()
    }
}

fn expected_header(run_id: bool, k: usize) -> Vec<String> {
    let mut h = vec!["window_start_ns".to_string(), "window_end_ns".to_string()];
    if run_id {
        h.push("run_id".into());
    }
    h.push("cluster".into());
    h.extend((0..k).map(|j| format!("q_{j}")));
    h
}

/// argmax with ties to the lowest index (the library's rule).
fn argmax(row: &[f64]) -> u64 {
    let mut best = 0;
    for (j, v) in row.iter().enumerate() {
        if *v > row[best] {
            best = j;
        }
    }
    best as u64
}

/// Every posterior row is a distribution whose argmax is the cluster.
fn check_posteriors(t: &Table, k: usize) {
    let clusters = t.u64s("cluster");
    for (i, (q, c)) in t.posteriors(k).iter().zip(&clusters).enumerate() {
        // Rows are normalised by one multiplication per entry: k roundings.
        let sum: f64 = q.iter().sum();
        assert!(
            (sum - 1.0).abs() <= 4.0 * k as f64 * f64::EPSILON,
            "row {i}: {q:?}"
        );
        assert!(q.iter().all(|v| (0.0..=1.0).contains(v)), "row {i}: {q:?}");
        assert_eq!(argmax(q), *c, "row {i}: cluster {c} is not argmax of {q:?}");
    }
}

fn read_json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn csv_output_and_report_on_the_bundled_borealtc_subset() {
    let dir = scratch("borealtc");
    let (csv, report) = (dir.join("c.csv"), dir.join("r.json"));
    let stdout = succeed(&[
        OsStr::new("--input"),
        mini().as_os_str(),
        OsStr::new("--k"),
        OsStr::new("5"),
        OsStr::new("--out"),
        csv.as_os_str(),
        OsStr::new("--report"),
        report.as_os_str(),
    ]);
    assert!(stdout.contains("Hungarian TPR"), "{stdout}");

    let set = windows_of(&[mini()]);
    assert_eq!(set.len(), 503, "the README's window count");
    let t = Table::read(&csv);
    assert_eq!(t.header, expected_header(true, 5));
    assert_eq!(t.rows.len(), set.len(), "one row per window");
    assert_eq!(t.u64s("window_start_ns"), set.start_ns);
    assert_eq!(t.u64s("window_end_ns"), set.end_ns);
    let runs = t.strings("run_id");
    let expected_runs: Vec<&str> = set
        .run
        .iter()
        .map(|&r| set.run_ids[r as usize].as_str())
        .collect();
    assert_eq!(runs, expected_runs);
    let starts = t.u64s("window_start_ns");
    for i in 1..t.rows.len() {
        if runs[i] == runs[i - 1] {
            assert!(starts[i] > starts[i - 1], "row {i}: time must increase");
        }
    }
    check_posteriors(&t, 5);

    let r = read_json(&report);
    assert_eq!(r["windows"], 503);
    let c = &r["clustering"];
    let sizes: Vec<u64> = c["sizes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(sizes.iter().sum::<u64>(), 503);
    let clusters = t.u64s("cluster");
    for (j, &s) in sizes.iter().enumerate() {
        let in_csv = clusters.iter().filter(|&&c| c == j as u64).count() as u64;
        assert_eq!(s, in_csv, "size of cluster {j}");
    }
    let labels: Vec<u64> = c["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap())
        .collect();
    assert_eq!(labels, clusters);
    let means = c["means"].as_array().unwrap();
    assert_eq!(means.len(), 5);
    assert!(means.iter().all(|m| f64s(m).len() == 6), "means are k × d");
    let objective = f64s(&c["objective"]);
    assert_eq!(
        objective.len() as u64,
        c["iterations"].as_u64().unwrap() + 1
    );
    let s = c["neighbours"].as_u64().unwrap();
    assert!(s > 0 && s.is_multiple_of(2), "S = {s}");
    assert!(c["neighbours_mean"].as_f64().unwrap() > 0.0);
    let l = &r["labels"];
    assert_eq!(l["labelled"], 503);
    let (tpr, ari, ami) = (
        l["tpr"].as_f64().unwrap(),
        l["ari"].as_f64().unwrap(),
        l["ami"].as_f64().unwrap(),
    );
    assert!((0.0..=1.0).contains(&tpr), "TPR {tpr}");
    assert!((-1.0..=1.0).contains(&ari) && (-1.0..=1.0).contains(&ami));
    // Measured on the bundled subset (15 runs, 503 windows; issue 14):
    // MRF-EM with the dwell-bounded S̄ = 2: TPR 0.530, ARI 0.313, AMI 0.410
    // (unbounded S̄ = 4: 0.539, 0.328, 0.429; GMM-EM alone: 0.475, 0.196,
    // 0.253). The bounds sit a few points under, so a regression fails.
    assert!(tpr > 0.50 && ari > 0.29 && ami > 0.39, "{l}");
    // The guards ran and found nothing to report on these runs.
    let m = &c["mrf"];
    assert_eq!(m["fallback"], false, "{m}");
    assert_eq!(m["start_clusters"], 5);
    assert_eq!(m["final_clusters"], 5);
    assert_eq!(m["vanish_rule"], "last-good");
    assert!(c["neighbours_unbounded"].as_u64().unwrap() >= s);
}

/// The report's MRF objective is what the library's pipeline records on the
/// same windows (z-score → PCA-MRF → GMM-EM → S̄ → MRF-EM), and every step
/// keeps the documented bound L2_{t+1} ≥ L2_t − G_t (G the Jensen gap).
#[test]
fn report_objective_is_the_library_pipeline_and_keeps_the_jensen_bound() {
    let inputs = four_runs();
    let dir = scratch("objective");
    let report = dir.join("r.json");
    let mut args: Vec<&OsStr> = vec![OsStr::new("--input")];
    args.extend(inputs.iter().map(|p| p.as_os_str()));
    args.extend(
        ["--k", "4", "--out", "-", "--report"]
            .iter()
            .map(OsStr::new),
    );
    args.push(report.as_os_str());
    let stdout = succeed(&args);
    assert!(
        stdout.starts_with("window_start_ns,"),
        "stdout is the table"
    );
    let t = Table::parse(&stdout);
    let r = read_json(&report);
    let reported = f64s(&r["clustering"]["objective"]);
    let s = r["clustering"]["neighbours"].as_u64().unwrap() as usize;

    let set = windows_of(&inputs);
    assert_eq!(t.rows.len(), set.len());
    let d = set.dim();
    let seqs: Vec<usize> = (0..4).map(|r| set.rows_of_run(r).len()).collect();
    let mut x = set.features.clone();
    ZScore::fit(&x, d).unwrap().transform(&mut x).unwrap();
    let start = InitialModel::fit(&x, d, &seqs, &InitParams::new(4, Init::PcaMrf)).unwrap();
    let gmm = GmmEm::fit(&x, d, &GmmEmParams::from_model(start.model)).unwrap();
    let est = NeighbourSize::estimate(&x, d, &seqs, &NeighbourSizeParams::new(4)).unwrap();
    assert_eq!(est.size, s);
    let p = MrfEmParams::new(s);
    let mrf = MrfEm::fit(&x, d, &seqs, &gmm.model, &p).unwrap();
    assert_eq!(mrf.objective.len(), reported.len());
    for (t, (a, b)) in mrf.objective.iter().zip(&reported).enumerate() {
        // JSON carries the shortest round-trip decimal; serde_json's default
        // parser may land one ulp off it.
        assert!(
            (a - b).abs() <= 2.0 * f64::EPSILON * a.abs(),
            "L2_{t}: {a} vs {b}"
        );
    }
    let clusters = t.u64s("cluster");
    let lib: Vec<u64> = mrf.labels.iter().map(|&l| u64::from(l)).collect();
    assert_eq!(clusters, lib);
    for t in 0..mrf.iterations {
        let at_t = MrfEm::fit(
            &x,
            d,
            &seqs,
            &gmm.model,
            &MrfEmParams {
                max_iter: t,
                tol: 0.0,
                ..p
            },
        )
        .unwrap();
        assert_eq!(at_t.final_objective(), mrf.objective[t]);
        let gap = at_t.jensen_gap(&x, d, &seqs, &p).unwrap();
        let slack = 1e-12 * mrf.objective[t].abs();
        assert!(gap >= -slack, "negative gap {gap}");
        assert!(
            reported[t + 1] >= reported[t] - gap - slack,
            "iteration {}: {} → {} with Jensen gap {gap}",
            t + 1,
            reported[t],
            reported[t + 1]
        );
    }
}

/// Rows per run id, in order, of a CSV with a run_id column.
fn by_run(t: &Table) -> BTreeMap<String, Vec<Vec<String>>> {
    let c = t.col("run_id");
    let mut m: BTreeMap<String, Vec<Vec<String>>> = BTreeMap::new();
    for row in &t.rows {
        let mut rest = row.clone();
        let id = rest.remove(c);
        m.entry(id).or_default().push(rest);
    }
    m
}

/// Each file is its own time sequence: its rows carry its run id, and
/// clustering the same files in another order gives every window the same
/// cluster and posterior up to rounding. Were the rows one sequence, the
/// neighbours at the joins (A–B, B–C, C–D against D–B, B–A, A–C) and with them
/// q and L2 would change.
#[test]
fn files_keep_their_run_ids_and_their_order_does_not_matter() {
    let files = four_runs();
    let dir = scratch("order");
    let go = |order: &[usize], name: &str| {
        let (csv, report) = (
            dir.join(format!("{name}.csv")),
            dir.join(format!("{name}.json")),
        );
        let mut args: Vec<&OsStr> = vec![OsStr::new("--input")];
        args.extend(order.iter().map(|&i| files[i].as_os_str()));
        args.extend(["--k", "4", "--neighbours", "4", "--out"].map(OsStr::new));
        args.push(csv.as_os_str());
        args.push(OsStr::new("--report"));
        args.push(report.as_os_str());
        succeed(&args);
        (Table::read(&csv), read_json(&report))
    };
    let (a, ra) = go(&[0, 1, 2, 3], "abcd");
    let (b, rb) = go(&[3, 1, 0, 2], "dbac");
    assert_eq!(a.header, expected_header(true, 4));
    let (ma, mb) = (by_run(&a), by_run(&b));
    let stems: Vec<String> = files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        ma.keys().cloned().collect::<Vec<_>>(),
        {
            let mut s = stems.clone();
            s.sort();
            s
        },
        "every file's rows carry its run id"
    );
    // The run ids of the second run appear in its input order, each once as a block.
    let mut order_b: Vec<String> = b.strings("run_id");
    order_b.dedup();
    assert_eq!(order_b, [3, 1, 0, 2].map(|i| stems[i].clone()));
    for (id, rows) in &ma {
        let single = windows_of(&[files[stems.iter().position(|s| s == id).unwrap()].clone()]);
        assert_eq!(
            rows.len(),
            single.len(),
            "{id}: one row per window of the file"
        );
        let other = &mb[id];
        assert_eq!(rows.len(), other.len());
        for (i, (x, y)) in rows.iter().zip(other).enumerate() {
            assert_eq!(x[..3], y[..3], "{id} window {i}: times and cluster");
            for (u, v) in x[3..].iter().zip(&y[3..]) {
                let (u, v): (f64, f64) = (u.parse().unwrap(), v.parse().unwrap());
                assert!((u - v).abs() <= 1e-9, "{id} window {i}: q {u} vs {v}");
            }
        }
    }
    let (la, lb) = (
        f64s(&ra["clustering"]["objective"]),
        f64s(&rb["clustering"]["objective"]),
    );
    let (la, lb) = (la.last().unwrap(), lb.last().unwrap());
    assert!((la - lb).abs() <= 1e-9 * la.abs(), "final L2 {la} vs {lb}");
}

fn require_python_packages() {
    let out = Command::new("python3")
        .args(["-c", "import mcap, mcap_ros2, rosbags, numpy"])
        .output()
        .unwrap_or_else(|e| {
            panic!("python3 is needed for this test ({e}); then run: {PIP_INSTALL}")
        });
    assert!(
        out.status.success(),
        "the Python packages of this test are missing ({}); run: {PIP_INSTALL}",
        String::from_utf8_lossy(&out.stderr).trim()
    );
}

/// The independent reader: terrain-log's `check_mcap.py` (Python `mcap`,
/// CRCs checked, summary counts compared).
fn python_read(path: &Path) -> Value {
    require_python_packages();
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../terrain-log/tests/python/check_mcap.py");
    let out = Command::new("python3")
        .arg("-B")
        .arg(script)
        .arg(path)
        .arg("complete")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "check_mcap.py failed on {}:\n{}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(
        v["error"].is_null(),
        "Python mcap rejected {}: {}",
        path.display(),
        v["error"]
    );
    v
}

/// `/terrain/cluster` of `mcap` equals the CSV rows, in terrain-log's reader
/// and in Python's.
fn check_mcap_against_csv(mcap: &Path, rows: &[Vec<String>], k: usize) {
    let log = LogReader::open(mcap, &ReadOptions::default()).unwrap();
    let records: Vec<(u64, ClusterRecord)> = log
        .records::<ClusterRecord>()
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(
        records.len(),
        rows.len(),
        "{}: one message per window",
        mcap.display()
    );
    let py = python_read(mcap);
    let py_rows = py["json"]["/terrain/cluster"].as_array().unwrap();
    assert_eq!(py["messages"].as_u64().unwrap() as usize, rows.len());
    assert_eq!(py_rows.len(), rows.len());
    for (i, ((log_time, rec), row)) in records.iter().zip(rows).enumerate() {
        let q: Vec<f64> = row[3..3 + k].iter().map(|v| v.parse().unwrap()).collect();
        let expected = ClusterRecord {
            window_start_ns: row[0].parse().unwrap(),
            window_end_ns: row[1].parse().unwrap(),
            cluster: row[2].parse().unwrap(),
            posterior: Some(q),
        };
        assert_eq!(rec, &expected, "window {i}");
        assert_eq!(*log_time, expected.window_end_ns);
        assert_eq!(
            py_rows[i],
            serde_json::to_value(&expected).unwrap(),
            "python, window {i}"
        );
    }
}

#[test]
fn mcap_output_reads_back_with_terrain_log_and_python_mcap() {
    let dir = scratch("mcap-out");
    let file = mini().join("SNOW/imu_16.csv");
    let (csv, mcap) = (dir.join("c.csv"), dir.join("clusters.mcap"));
    for out in [&csv, &mcap] {
        succeed(&[
            OsStr::new("--input"),
            file.as_os_str(),
            OsStr::new("--k"),
            OsStr::new("3"),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
    }
    let t = Table::read(&csv);
    assert_eq!(t.header, expected_header(false, 3));
    check_mcap_against_csv(&mcap, &t.rows, 3);
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        left.len(),
        2,
        "exactly the named file, no partial one: {left:?}"
    );

    // Several recordings: one file per run (a record has no run field).
    let files = &four_runs()[..2];
    let (csv2, mcap2) = (dir.join("two.csv"), dir.join("two.mcap"));
    for out in [&csv2, &mcap2] {
        let mut args: Vec<&OsStr> = vec![OsStr::new("--input")];
        args.extend(files.iter().map(|p| p.as_os_str()));
        args.extend(["--k", "3", "--out"].map(OsStr::new));
        args.push(out.as_os_str());
        succeed(&args);
    }
    let per_run = by_run(&Table::read(&csv2));
    assert_eq!(per_run.len(), 2);
    for (id, rows) in &per_run {
        check_mcap_against_csv(&dir.join(format!("two_{id}.mcap")), rows, 3);
    }
    assert!(!mcap2.exists(), "several runs do not share one file");
}

#[test]
fn mcap_input_written_by_terrain_log_clusters_like_its_csv() {
    let dir = scratch("mcap-in");
    let file = mini().join("SNOW/imu_16.csv");
    let csv = read_imu_csv(&file).unwrap();
    let mut w = LogWriter::create(LogWriterParams {
        dir: dir.clone(),
        prefix: "drive".into(),
        ..LogWriterParams::default()
    })
    .unwrap();
    for s in &csv.samples {
        w.write_imu_reading(s.timestamp_ns, s.accel, s.gyro)
            .unwrap();
    }
    let logs = w.finish().unwrap();
    assert_eq!(logs.len(), 1);
    let (from_csv, from_mcap) = (dir.join("csv.out.csv"), dir.join("mcap.out.csv"));
    for (input, out) in [(&file, &from_csv), (&logs[0], &from_mcap)] {
        succeed(&[
            OsStr::new("--input"),
            input.as_os_str(),
            OsStr::new("--k"),
            OsStr::new("2"),
            // A gyro channel too: both halves of the IMU message round-trip.
            OsStr::new("--channels"),
            OsStr::new("az,gx"),
            OsStr::new("--out"),
            out.as_os_str(),
        ]);
    }
    let (a, b) = (
        std::fs::read_to_string(&from_csv).unwrap(),
        std::fs::read_to_string(&from_mcap).unwrap(),
    );
    assert_eq!(
        Table::parse(&a).rows.len(),
        45,
        "the README's window count of SNOW/16"
    );
    assert_eq!(a, b, "the same samples give the same clustering");
}

#[test]
fn rosbag2_bag_written_by_rosbags_clusters_like_its_csv() {
    require_python_packages();
    let dir = scratch("rosbag");
    let file = mini().join("ICE/imu_03.csv");
    let bag = dir.join("bag");
    let out = Command::new("python3")
        .arg("-B")
        .arg(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/csv_to_rosbag.py"))
        .arg(&file)
        .arg(&bag)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "csv_to_rosbag.py failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (from_csv, from_bag) = (dir.join("csv.out.csv"), dir.join("bag.out.csv"));
    let args = |input: &Path, out: &Path| {
        vec![
            OsStr::new("--input").to_owned(),
            input.as_os_str().to_owned(),
            "--k".into(),
            "3".into(),
            "--channels".into(),
            "az,gz".into(),
            "--out".into(),
            out.as_os_str().to_owned(),
        ]
    };
    succeed(&args(&file, &from_csv));
    // The bag folder (metadata.yaml + MCAP); its IMU topic is found by schema.
    succeed(&args(&bag, &from_bag));
    let (a, b) = (
        std::fs::read_to_string(&from_csv).unwrap(),
        std::fs::read_to_string(&from_bag).unwrap(),
    );
    assert_eq!(Table::parse(&a).rows.len(), 43);
    assert_eq!(a, b, "the bag holds the CSV's samples");
    // A topic of another schema is refused by name.
    let mut bad = args(&bag, &dir.join("x.csv"));
    bad.extend(["--topic".into(), "/chatter".into()]);
    let (_, e) = fail(&bad);
    assert!(
        e.contains("/chatter") && e.contains("sensor_msgs/msg/Imu"),
        "{e}"
    );
}

#[test]
fn the_same_seed_gives_byte_identical_output() {
    let dir = scratch("determinism");
    for init in ["pca-mrf", "random"] {
        let outs: Vec<String> = (0..2)
            .map(|i| {
                let out = dir.join(format!("{init}-{i}.csv"));
                succeed(&[
                    OsStr::new("--input"),
                    mini().as_os_str(),
                    OsStr::new("--init"),
                    OsStr::new(init),
                    OsStr::new("--seed"),
                    OsStr::new("7"),
                    OsStr::new("--out"),
                    out.as_os_str(),
                ]);
                std::fs::read_to_string(&out).unwrap()
            })
            .collect();
        assert_eq!(outs[0].lines().count(), 504);
        assert!(outs[0] == outs[1], "--init {init} --seed 7 twice differs");
    }
}

#[test]
fn gmm_kmeans_neighbours_zero_and_estimated_k_run() {
    let dir = scratch("models");
    let go = |name: &str, extra: &[&str]| {
        let (csv, report) = (
            dir.join(format!("{name}.csv")),
            dir.join(format!("{name}.json")),
        );
        let data = mini();
        let mut args: Vec<&OsStr> = vec![OsStr::new("--input"), data.as_os_str()];
        args.extend(extra.iter().map(OsStr::new));
        args.push(OsStr::new("--out"));
        args.push(csv.as_os_str());
        args.push(OsStr::new("--report"));
        args.push(report.as_os_str());
        succeed(&args);
        (std::fs::read_to_string(&csv).unwrap(), read_json(&report))
    };
    let (gmm, rg) = go("gmm", &["--model", "gmm"]);
    let t = Table::parse(&gmm);
    assert_eq!(t.header, expected_header(true, 5));
    check_posteriors(&t, 5);
    let ll = f64s(&rg["clustering"]["objective"]);
    for w in ll.windows(2) {
        // EM never lowers the likelihood (rounding aside).
        assert!(w[1] >= w[0] - 1e-9 * w[0].abs(), "{ll:?}");
    }
    assert!(rg["clustering"]["neighbours"].is_null());

    // S = 0 is GMM-EM from the same model, bit for bit (A33).
    let (s0, r0) = go("s0", &["--neighbours", "0"]);
    assert!(s0 == gmm, "--neighbours 0 differs from --model gmm");
    assert_eq!(r0["clustering"]["neighbours"], 0);

    let (km, rk) = go("kmeans", &["--model", "kmeans"]);
    let t = Table::parse(&km);
    let mut h = expected_header(true, 0);
    assert_eq!(t.header, h, "k-means has no posterior columns");
    assert!(t.u64s("cluster").iter().all(|&c| c < 5));
    assert_eq!(rk["clustering"]["means"].as_array().unwrap().len(), 5);

    let (auto, ra) = go(
        "auto",
        &["--k", "auto", "--k-method", "bic", "--k-max", "6"],
    );
    let k = ra["k_estimation"]["k"].as_u64().unwrap() as usize;
    assert!((1..=6).contains(&k), "k = {k}");
    assert_eq!(ra["k_estimation"]["method"], "bic");
    let t = Table::parse(&auto);
    h = expected_header(true, k);
    assert_eq!(t.header, h);
    check_posteriors(&t, k);
    assert_eq!(ra["clustering"]["sizes"].as_array().unwrap().len(), k);
}

fn write(path: &Path, text: &str) -> PathBuf {
    std::fs::write(path, text).unwrap();
    path.to_path_buf()
}

/// A CSV of `n` samples at 100 Hz whose az is `az(i)`.
fn synthetic_csv(path: &Path, n: usize, az: impl Fn(usize) -> String) -> PathBuf {
    let mut text = String::from("time,ax,ay,az\n");
    for i in 0..n {
        text.push_str(&format!("{},0.25,-0.5,{}\n", i as f64 / 100.0, az(i)));
    }
    write(path, &text)
}

#[test]
fn errors_name_the_file_the_value_and_the_option() {
    let dir = scratch("errors");
    let out = dir.join("o.csv");
    let o = out.to_str().unwrap();
    let snow = mini().join("SNOW/imu_16.csv");
    let snow = snow.to_str().unwrap();

    let (code, e) = fail(&["--input", snow, "--k", "100000", "--out", o]);
    assert_eq!(code, 1);
    assert!(e.contains("45 windows") && e.contains("k = 100000"), "{e}");

    let nan = synthetic_csv(&dir.join("nan.csv"), 600, |i| {
        if i == 321 {
            "NaN".into()
        } else {
            format!("{}", 9.81 + (i as f64 * 0.7).sin())
        }
    });
    let (_, e) = fail(&["--input", nan.to_str().unwrap(), "--out", o]);
    // Sample 321 is on line 323 (the header is line 1).
    assert!(
        e.contains("nan.csv:323") && e.contains("column az") && e.contains("not finite"),
        "{e}"
    );

    let flat = synthetic_csv(&dir.join("flat.csv"), 3000, |_| "9.81".into());
    let (_, e) = fail(&["--input", flat.to_str().unwrap(), "--k", "2", "--out", o]);
    assert!(
        e.contains("degenerate features")
            && e.contains("every feature column is constant")
            && e.contains("az.lb1 = 0")
            && e.contains("--channels az"),
        "{e}"
    );

    let short = synthetic_csv(&dir.join("short.csv"), 100, |i| format!("{}", i % 7));
    let (_, e) = fail(&["--input", short.to_str().unwrap(), "--out", o]);
    assert!(
        e.contains("short.csv: 100 samples") && e.contains("128"),
        "{e}"
    );

    // An MCAP log without IMU messages.
    let mut w = LogWriter::create(LogWriterParams {
        dir: dir.clone(),
        prefix: "empty".into(),
        ..LogWriterParams::default()
    })
    .unwrap();
    w.write_record(
        5,
        &ClusterRecord {
            window_start_ns: 1,
            window_end_ns: 5,
            cluster: 0,
            posterior: None,
        },
    )
    .unwrap();
    let empty = w.finish().unwrap().remove(0);
    let (_, e) = fail(&["--input", empty.to_str().unwrap(), "--out", o]);
    assert!(
        e.contains(empty.file_name().unwrap().to_str().unwrap())
            && e.contains("/imu/data")
            && e.contains("no messages"),
        "{e}"
    );

    let (_, e) = fail(&["--input", snow]);
    assert!(e.contains("--out is required"), "{e}");
    // Choice flags are clap value enums: a usage error (exit 2) naming the
    // flag, the value and the choices.
    let (code, e) = fail(&["--input", snow, "--init", "pca_mrf", "--out", o]);
    assert_eq!(code, 2);
    assert!(
        e.contains("'pca_mrf'") && e.contains("--init") && e.contains("pca-mrf"),
        "{e}"
    );
    let (_, e) = fail(&["--input", snow, "--k", "0", "--out", o]);
    assert!(e.contains("--k 0"), "{e}");
    let (_, e) = fail(&["--input", snow, "--neighbours", "3", "--out", o]);
    assert!(e.contains("--neighbours 3"), "{e}");
    let (_, e) = fail(&[
        "--input",
        snow,
        "--k",
        "auto",
        "--k-method",
        "elbow",
        "--out",
        o,
    ]);
    assert!(e.contains("--k-method") && e.contains("elbow"), "{e}");
    let missing = dir.join("no-such.csv");
    let (_, e) = fail(&["--input", missing.to_str().unwrap(), "--out", o]);
    assert!(
        e.contains("no-such.csv") && e.contains("no such file"),
        "{e}"
    );
    // clap's usage errors exit with 2.
    let (code, e) = fail(&["--input", snow, "--out", o, "--clusters", "5"]);
    assert_eq!(code, 2);
    assert!(e.contains("--clusters"), "{e}");
    assert!(!out.exists(), "no failing run wrote its output");
}

/// `--k auto --k-method consensus-ari|consensus-ami` end to end: four
/// recordings (four sequences), the az DAS representations, every candidate
/// from 2 to --k-max scored, and the clustering run with the chosen k.
#[test]
fn k_auto_by_consensus_scores_every_candidate_and_clusters_with_its_choice() {
    let dir = scratch("consensus");
    let files: Vec<PathBuf> = [
        "ASPHALT/imu_00.csv",
        "FLOORING/imu_01.csv",
        "ICE/imu_03.csv",
        "SANDY_LOAM/imu_05.csv",
    ]
    .iter()
    .map(|f| mini().join(f))
    .collect();
    for method in ["consensus-ari", "consensus-ami"] {
        let (csv, report) = (
            dir.join(format!("{method}.csv")),
            dir.join(format!("{method}.json")),
        );
        let mut args: Vec<&OsStr> = vec![OsStr::new("--input")];
        args.extend(files.iter().map(|f| f.as_os_str()));
        let flags = ["--k", "auto", "--k-method", method, "--k-max", "4", "--out"];
        args.extend(flags.iter().map(OsStr::new));
        args.push(csv.as_os_str());
        args.push(OsStr::new("--report"));
        args.push(report.as_os_str());
        succeed(&args);
        let r = read_json(&report);
        assert_eq!(r["k_estimation"]["method"], method);
        let candidates: Vec<u64> = r["k_estimation"]["scores"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s[0].as_u64().unwrap())
            .collect();
        assert_eq!(candidates, vec![2, 3, 4]);
        let k = r["k_estimation"]["k"].as_u64().unwrap() as usize;
        assert!((2..=4).contains(&k), "k = {k}");
        let t = Table::parse(&std::fs::read_to_string(&csv).unwrap());
        assert_eq!(t.header, expected_header(true, k));
        check_posteriors(&t, k);
        assert_eq!(r["clustering"]["sizes"].as_array().unwrap().len(), k);
    }
}
