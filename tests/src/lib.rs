//! Workspace integration tests live in `tests/tests/`; this library holds what
//! they share: paths, the `terraind` binary, processes under a watchdog,
//! unique service names, a small trained model, the Python reference tools.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The workspace root (the parent of this package's folder).
pub fn workspace_root() -> PathBuf {
    let here = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    here.parent().map_or(here.clone(), PathBuf::from)
}

/// The bundled BorealTC subset, `data/borealtc-mini`.
pub fn bundled_borealtc() -> PathBuf {
    workspace_root().join("data/borealtc-mini")
}

/// The `terraind` binary of this build (`target/<profile>/terraind`, next to
/// the test binary's `deps` folder). `cargo test --workspace` and `cargo test
/// -p terraind -p terrain-tests` build it before any test runs.
///
/// # Panics
/// If it has not been built.
pub fn terraind_bin() -> PathBuf {
    let bin = profile_dir().join("terraind");
    assert!(
        bin.exists(),
        "{} is missing: run the tests with `cargo test -p terraind -p terrain-tests` (or --workspace) so that it is built",
        bin.display()
    );
    bin
}

/// The `imu-publisher` helper binary of this package.
pub fn imu_publisher_bin() -> PathBuf {
    profile_dir().join("imu-publisher")
}

/// `target/<profile>`: the test binary runs from its `deps` folder.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap_or_default();
    exe.parent()
        .and_then(Path::parent)
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// A fresh, empty scratch directory for `name` (under the target's tmp dir).
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir()
        .join("terrain-tests")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    dir
}

/// A service-name base no other test (or test run) uses.
pub fn unique_base(test: &str) -> String {
    static N: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!(
        "terrain-test/{test}/{}-{nanos}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// Trains the small test model (GMM on az, ax LB features of the bundled
/// data, no filter selection) into `dir/model.json` with the real CLI.
pub fn train_model(dir: &Path, channels: &str) -> PathBuf {
    let out = dir.join(format!("model-{}.json", channels.replace(',', "")));
    let status = Command::new(terraind_bin())
        .args([
            "train",
            "--classifier",
            "gmm",
            "--no-filter-selection",
            "--channels",
            channels,
        ])
        .arg("--input")
        .arg(bundled_borealtc())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap_or_else(|e| panic!("terraind train: {e}"));
    assert!(
        status.status.success(),
        "terraind train failed: {}",
        String::from_utf8_lossy(&status.stderr)
    );
    out
}

/// Kills every registered child with SIGKILL once `limit` has passed, so
/// that a wedged process fails the test instead of hanging CI. Dropping it
/// disarms it.
pub struct Watchdog {
    pids: Arc<Mutex<Vec<u32>>>,
    done: Arc<AtomicBool>,
}

impl Watchdog {
    /// Starts the timer.
    pub fn new(limit: Duration) -> Self {
        let w = Watchdog {
            pids: Arc::default(),
            done: Arc::default(),
        };
        let (pids, done) = (Arc::clone(&w.pids), Arc::clone(&w.done));
        std::thread::spawn(move || {
            let start = Instant::now();
            while start.elapsed() < limit {
                if done.load(Ordering::Relaxed) {
                    return;
                }
                std::thread::sleep(Duration::from_millis(50));
            }
            let pids = pids.lock().map(|p| p.clone()).unwrap_or_default();
            eprintln!("watchdog: {limit:?} passed, killing {pids:?}");
            for pid in pids {
                signal(pid, "KILL");
            }
        });
        w
    }

    /// Registers a child.
    pub fn watch(&self, child: &Child) {
        if let Ok(mut p) = self.pids.lock() {
            p.push(child.id());
        }
    }

    /// Stops the timer.
    pub fn disarm(&self) {
        self.done.store(true, Ordering::Relaxed);
    }
}

impl Drop for Watchdog {
    fn drop(&mut self) {
        self.disarm();
    }
}

/// Sends signal `name` (`TERM`, `KILL`, `INT`) to `pid`.
pub fn signal(pid: u32, name: &str) {
    let _ = Command::new("kill")
        .arg(format!("-{name}"))
        .arg(pid.to_string())
        .status();
}

/// A child process killed (SIGKILL) when dropped, unless already waited for.
pub struct Proc {
    /// The child.
    pub child: Option<Child>,
    /// What it is, for messages.
    pub what: String,
}

impl Proc {
    /// Spawns `cmd` with piped stderr/stdout, under `watchdog`.
    pub fn spawn(mut cmd: Command, what: &str, watchdog: &Watchdog) -> Proc {
        cmd.stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped());
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("spawning {what}: {e}"));
        watchdog.watch(&child);
        Proc {
            child: Some(child),
            what: what.to_string(),
        }
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Sends a signal.
    pub fn signal(&self, name: &str) {
        signal(self.pid(), name);
    }

    /// Whether it is still running.
    pub fn running(&mut self) -> bool {
        self.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(None)))
    }

    /// Waits for it to exit and returns its output.
    pub fn wait(mut self) -> Output {
        let child = self
            .child
            .take()
            .unwrap_or_else(|| panic!("{} already waited", self.what));
        child
            .wait_with_output()
            .unwrap_or_else(|e| panic!("waiting for {}: {e}", self.what))
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        if let Some(c) = self.child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Polls `f` every 20 ms until it returns `Some` or `limit` passes.
pub fn wait_for<T>(limit: Duration, mut f: impl FnMut() -> Option<T>) -> Option<T> {
    let start = Instant::now();
    loop {
        if let Some(v) = f() {
            return Some(v);
        }
        if start.elapsed() > limit {
            return None;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The exact install line of the Python packages the tests need.
pub const PIP_INSTALL: &str = "python3 -m pip install -r scripts/requirements-test.txt";

/// Fails (never skips) when a Python module is missing.
pub fn require_python(modules: &str) {
    let out = Command::new("python3")
        .args(["-c", &format!("import {modules}")])
        .output()
        .unwrap_or_else(|e| {
            panic!("python3 is needed for this test ({e}); then run: {PIP_INSTALL}")
        });
    assert!(
        out.status.success(),
        "Python modules missing ({}); run: {PIP_INSTALL}",
        String::from_utf8_lossy(&out.stderr).trim()
    );
}

/// terrain-log's reference reader script (Python `mcap` + `mcap-ros2-support`).
pub fn check_mcap_script() -> PathBuf {
    workspace_root().join("crates/terrain-log/tests/python/check_mcap.py")
}

/// Runs the Python `mcap` reader on `path` in `mode` (`complete` or
/// `partial`) and returns its JSON report (see check_mcap.py).
pub fn python_read_mcap(path: &Path, mode: &str) -> String {
    require_python("mcap, mcap_ros2");
    let out = Command::new("python3")
        .arg("-B")
        .arg(check_mcap_script())
        .arg(path)
        .arg(mode)
        .output()
        .unwrap_or_else(|e| panic!("python3: {e}"));
    assert!(
        out.status.success(),
        "check_mcap.py failed on {}:\n{}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The `.mcap` files of a directory, sorted.
pub fn mcap_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| {
            r.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// Wheel reading `k` of `imu-publisher --wheel-every` at `timestamp_ns`:
/// two sides, both parts valid, values exact in binary.
pub fn wheel_reading(k: u64, timestamp_ns: u64) -> terrain_msgs::WheelState {
    let x = (k % 1024) as f64;
    terrain_msgs::WheelState::two_sided(
        timestamp_ns,
        k,
        [0.5 + x / 1024.0, 0.25 - x / 2048.0],
        [2.0 + x / 256.0, 3.0 - x / 512.0],
    )
}

/// How long the shared service helpers below wait for a daemon.
pub const SERVICE_WAIT: Duration = Duration::from_secs(25);

/// The bundled snow run the daemon tests publish.
pub fn snow_run() -> PathBuf {
    bundled_borealtc().join("SNOW/imu_01.csv")
}

/// Opens the status subscriber once the daemon on `base` has created it.
pub fn status_subscriber(
    node: &iceoryx2::node::Node<terrain_daemon::services::Ipc>,
    base: &str,
) -> terrain_daemon::services::ListeningSubscriber<terrain_msgs::Status> {
    use terrain_daemon::config::{ServiceLimits, ServiceNames};
    let names = ServiceNames::with_base(base);
    wait_for(SERVICE_WAIT, || {
        terrain_daemon::services::status_subscriber(node, &names, &ServiceLimits::default()).ok()
    })
    .unwrap_or_else(|| panic!("the daemon on {base} creates no status service"))
}

/// The newest status once one satisfies `until`; panics after
/// [`SERVICE_WAIT`] with the last status received.
pub fn latest_status(
    sub: &terrain_daemon::services::ListeningSubscriber<terrain_msgs::Status>,
    until: impl Fn(&terrain_msgs::Status) -> bool,
) -> terrain_msgs::Status {
    let mut last = terrain_msgs::Status::default();
    let start = Instant::now();
    while start.elapsed() < SERVICE_WAIT {
        while let Some(s) = sub
            .try_receive()
            .unwrap_or_else(|e| panic!("status receive: {e:?}"))
        {
            last = s;
        }
        if until(&last) {
            return last;
        }
        sub.wait(Duration::from_millis(20))
            .unwrap_or_else(|e| panic!("status wait: {e:?}"));
    }
    panic!("no status satisfied the condition; last: {last:?}");
}

/// The estimate records of a recording or replay MCAP.
pub fn estimates_of(path: &Path) -> Vec<terrain_log::EstimateRecord> {
    let read = || -> Result<Vec<terrain_log::EstimateRecord>, terrain_log::LogError> {
        let log = terrain_log::LogReader::open(path, &terrain_log::ReadOptions::default())?;
        log.json::<terrain_log::EstimateRecord>(terrain_log::ESTIMATE_TOPIC)?
            .map(|r| r.map(|(_, e)| e))
            .collect()
    };
    read().unwrap_or_else(|e| panic!("estimates of {}: {e}", path.display()))
}

/// Runs `terraind --replay INPUT --model MODEL --out OUT` and returns its output.
pub fn replay_to(input: &Path, model: &Path, out: &Path) -> Output {
    Command::new(terraind_bin())
        .arg("--replay")
        .arg(input)
        .arg("--model")
        .arg(model)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap_or_else(|e| panic!("run terraind --replay: {e}"))
}
