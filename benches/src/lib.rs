//! Shared helpers of the benchmark binaries in `src/bin/`: the `terraind`
//! binary next to them, a small model trained with it, the daemon as a child
//! process, the bundled IMU data as one continuous stream, percentiles.
//!
//! Build and run (release): `cargo build --release -p terraind -p
//! terrain-benches`, then `target/release/<bench> --help`.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use hdrhistogram::Histogram;
use terrain_msgs::ImuSample;

/// The repository root.
pub fn root() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.parent().map_or(here.clone(), Path::to_path_buf)
}

/// The `terraind` binary beside this benchmark's executable.
pub fn terraind_bin() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let bin = exe.with_file_name("terraind");
    if bin.exists() {
        Ok(bin)
    } else {
        Err(format!(
            "{} is missing: cargo build --release -p terraind -p terrain-benches",
            bin.display()
        ))
    }
}

/// A scratch directory for `name`.
pub fn scratch(name: &str) -> Result<PathBuf, String> {
    let dir = std::env::temp_dir().join(format!("terrain-bench-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    Ok(dir)
}

/// Trains the benchmark model (GMM on az, ax LB features of the bundled
/// data, windows of 128 with hop `hop`) with `terraind train`.
pub fn train_model(dir: &Path, hop: usize) -> Result<PathBuf, String> {
    let out = dir.join(format!("model-hop{hop}.json"));
    let o = Command::new(terraind_bin()?)
        .args([
            "train",
            "--classifier",
            "gmm",
            "--channels",
            "az,ax",
            // Fixed features, not `train`'s defaults (log DAS of six axes
            // since issue 12), so that every version benchmarks the same
            // model: raw LB of az and ax, 12 columns.
            "--features",
            "lb",
            "--compression",
            "none",
            "--no-filter-selection",
            "--no-calibration",
        ])
        .args(["--hop", &hop.to_string()])
        .arg("--input")
        .arg(root().join("data/borealtc-mini"))
        .arg("--out")
        .arg(&out)
        .output()
        .map_err(|e| e.to_string())?;
    if !o.status.success() {
        return Err(format!(
            "terraind train: {}",
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    Ok(out)
}

/// Every bundled IMU run, one after the other, as one continuous 100 Hz
/// stream (timestamps `i` × 10 ms), repeated until `n` samples.
pub fn stream(n: usize) -> Result<Vec<ImuSample>, String> {
    let data = terrain_eval::dataset::open(&[root().join("data/borealtc-mini")])
        .map_err(|e| e.to_string())?;
    let all: Vec<_> = data
        .recordings
        .iter()
        .flat_map(|r| r.samples.iter())
        .collect();
    if all.is_empty() {
        return Err("no samples".into());
    }
    Ok((0..n)
        .map(|i| {
            let r = all[i % all.len()];
            ImuSample::new(i as u64 * 10_000_000, i as u64, r.accel, r.gyro)
        })
        .collect())
}

/// The daemon as a child process; SIGTERM on drop.
pub struct DaemonProcess {
    /// The child.
    pub child: Child,
}

impl DaemonProcess {
    /// Starts `terraind` with `args` (stderr inherited).
    pub fn start(args: &[String]) -> Result<Self, String> {
        let child = Command::new(terraind_bin()?)
            .args(args)
            .stdout(Stdio::null())
            .spawn()
            .map_err(|e| e.to_string())?;
        Ok(DaemonProcess { child })
    }

    /// Starts `terraind` serving `model` under the service base `base`, with
    /// `--wait strategy`, recording into `record_dir` (or `--no-record`), and
    /// logging warnings only.
    pub fn serve(
        model: &Path,
        base: &str,
        strategy: &str,
        record_dir: Option<&Path>,
    ) -> Result<Self, String> {
        let recording = match record_dir {
            Some(dir) => vec!["--record-dir".to_string(), dir.display().to_string()],
            None => vec!["--no-record".to_string()],
        };
        let mut args = vec![
            "--model".to_string(),
            model.display().to_string(),
            "--service-base".to_string(),
            base.to_string(),
        ];
        args.extend(recording);
        args.extend(["--wait", strategy, "--log", "warn"].map(String::from));
        DaemonProcess::start(&args)
    }

    /// Resident set size and its peak (VmRSS, VmHWM), KiB.
    pub fn rss_kib(&self) -> (u64, u64) {
        let text = std::fs::read_to_string(format!("/proc/{}/status", self.child.id()))
            .unwrap_or_default();
        let field = |name: &str| {
            text.lines()
                .find(|l| l.starts_with(name))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|v| v.parse().ok())
                .unwrap_or(0)
        };
        (field("VmRSS:"), field("VmHWM:"))
    }

    /// SIGTERM, then waits; returns the exit code.
    pub fn stop(mut self) -> Option<i32> {
        let _ = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status();
        let code = self.child.wait().ok().and_then(|s| s.code());
        std::mem::forget(self);
        code
    }
}

impl Drop for DaemonProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A latency histogram, 10 ns .. 10 s.
pub fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(10, 10_000_000_000, 3)
        .unwrap_or_else(|_| Histogram::new(3).unwrap_or_else(|_| std::process::abort()))
}

/// `p50 / p99 / p99.9 / max` of a histogram of ns, in µs.
pub fn percentiles(h: &Histogram<u64>) -> String {
    let us = |v: u64| v as f64 / 1000.0;
    format!(
        "n={} p50={:.1} µs p99={:.1} µs p99.9={:.1} µs max={:.1} µs",
        h.len(),
        us(h.value_at_quantile(0.5)),
        us(h.value_at_quantile(0.99)),
        us(h.value_at_quantile(0.999)),
        us(h.max())
    )
}

/// Sleeps in small steps until `cond` holds or `limit` passes.
pub fn wait_until(limit: Duration, mut cond: impl FnMut() -> bool) -> bool {
    let start = std::time::Instant::now();
    while start.elapsed() < limit {
        if cond() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

/// `--name value` from the command line, or `default`.
pub fn arg<T: std::str::FromStr>(name: &str, default: T) -> T {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}
