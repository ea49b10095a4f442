//! The long fuzz campaign (issue 15 item 5): seed files of every input
//! format, mutated by `terrain_fuzz`, fed to the release `terraind` the way a
//! user feeds it, each outcome classified.
//!
//! ```text
//! cargo build --release -p terraind -p terrain-benches
//! target/release/fuzz_campaign [--per-format 100000] [--formats csv,model,config,mcap,rosbag]
//!     [--mode spawn|in-process] [--jobs 2] [--timeout-s 10] [--mem-mb 2048] [--seed 0]
//!     [--show-errors]   (print the last line of each error message)
//! ```
//!
//! | format | seed | the command a case runs |
//! |---|---|---|
//! | `csv` | 1 000 rows of a bundled BorealTC run, plain and with a label column | `terraind --replay CASE.csv --model models/default.json` |
//! | `model` | `models/default.json` | `terraind --replay drive.csv --model CASE.json` |
//! | `config` | `terraind.toml` | `terraind --config CASE.toml --replay drive.csv` |
//! | `mcap` | our log of the drive (zstd, lz4, none) | `terraind --replay CASE.mcap --model models/default.json` |
//! | `rosbag` | a bag written by the ROS library `rosbags` (its MCAP and `metadata.yaml`) | `terraind --replay BAG/ --model models/default.json --topic /imu` |
//!
//! `--mode spawn` (the default) runs each case as its own process under
//! `prlimit --as` and `timeout -s KILL`, and classifies it by how it ended:
//! success (exit 0), clean error (exit 1 or 2 with a message), panic (exit
//! 101 or "panicked" on stderr), out of memory (an allocation failure),
//! signal (any other signal), timeout (killed at the time cap), other.
//! `--mode in-process` runs the same steps (`terrain_daemon::replay::run`,
//! the configuration's parse and validation) in this process, catching
//! panics: about 50× more cases per second, but it cannot contain an abort
//! or a hang (a case over the time cap ends the campaign with its seed).
//!
//! Every failing case is copied to `<scratch>/failures/` with its seed in the
//! name; the table at the end is what docs/reliability.md records.

use std::collections::BTreeMap;
use std::panic::AssertUnwindSafe;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use terrain_benches::{arg, root, scratch, terraind_bin};
use terrain_daemon::config::Config;
use terrain_daemon::replay::{ReplayJob, run};
use terrain_log::{Compression, LogWriter, LogWriterParams};

/// How one case ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Outcome {
    Success,
    CleanError,
    Panic,
    OutOfMemory,
    Signal,
    Timeout,
    Other,
}

const OUTCOMES: [Outcome; 7] = [
    Outcome::Success,
    Outcome::CleanError,
    Outcome::Panic,
    Outcome::OutOfMemory,
    Outcome::Signal,
    Outcome::Timeout,
    Outcome::Other,
];

impl Outcome {
    fn failed(self) -> bool {
        !matches!(self, Outcome::Success | Outcome::CleanError)
    }
}

/// A format: its seeds and how a case file is made from one.
struct Format {
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    text: bool,
    /// The case's file name (a bag is a directory).
    case_name: &'static str,
}

struct Campaign {
    terraind: PathBuf,
    model: PathBuf,
    drive: PathBuf,
    bag_mcap: Option<PathBuf>,
    timeout: Duration,
    mem_bytes: u64,
    in_process: bool,
    show_errors: bool,
    failures: PathBuf,
}

fn main() {
    if let Err(e) = main_inner() {
        eprintln!("fuzz_campaign: {e}");
        std::process::exit(1);
    }
}

fn main_inner() -> Result<(), String> {
    let per_format: u64 = arg("--per-format", 100_000);
    let jobs: usize = arg("--jobs", 2);
    let seed0: u64 = arg("--seed", 0);
    let formats: String = arg("--formats", "csv,model,config,mcap,rosbag".to_string());
    let mode: String = arg("--mode", "spawn".to_string());
    let dir = scratch("fuzz")?;
    let failures = dir.join("failures");
    std::fs::create_dir_all(&failures).map_err(|e| e.to_string())?;
    let root = root();
    let drive_text = head(&root.join("data/borealtc-mini/ASPHALT/imu_00.csv"), 1000)?;
    let drive = dir.join("drive.csv");
    std::fs::write(&drive, &drive_text).map_err(|e| e.to_string())?;
    let bag = rosbags_bag(&dir);
    let campaign = Arc::new(Campaign {
        terraind: terraind_bin()?,
        model: root.join("models/default.json"),
        drive: drive.clone(),
        bag_mcap: bag.as_ref().map(|b| b.join("bag.mcap")),
        timeout: Duration::from_secs(arg("--timeout-s", 10)),
        mem_bytes: arg::<u64>("--mem-mb", 2048) << 20,
        in_process: match mode.as_str() {
            "spawn" => false,
            "in-process" => true,
            m => return Err(format!("--mode {m}: expected spawn or in-process")),
        },
        show_errors: std::env::args().any(|a| a == "--show-errors"),
        failures,
    });
    let all = build_formats(&root, &dir, &drive_text, bag.as_deref())?;
    println!(
        "fuzz campaign {}: {per_format} cases per format, mode {mode}, {jobs} jobs, seeds from {seed0}, load {}",
        date(),
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .trim()
    );
    let mut table = Vec::new();
    for f in all
        .into_iter()
        .filter(|f| formats.split(',').any(|n| n == f.name))
    {
        let started = Instant::now();
        let counts = run_format(&campaign, &f, &dir, per_format, seed0, jobs);
        let secs = started.elapsed().as_secs_f64();
        println!("{}: {:?} in {secs:.0} s", f.name, counts);
        table.push((f.name, counts, secs));
    }
    print_table(&table, per_format);
    Ok(())
}

fn date() -> String {
    Command::new("date")
        .arg("-u")
        .arg("+%Y-%m-%d %H:%M UTC")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default()
}

fn head(path: &Path, lines: usize) -> Result<String, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok(text.lines().take(lines).collect::<Vec<_>>().join("\n") + "\n")
}

/// A bag written by the ROS library `rosbags` (the test script of
/// terrain-log), or `None` with a note when python3 or rosbags is missing.
fn rosbags_bag(dir: &Path) -> Option<PathBuf> {
    // rosbags names the MCAP after the folder: bag/bag.mcap.
    let bag = dir.join("rosbag-seed").join("bag");
    let script = root().join("crates/terrain-log/tests/python/write_rosbag.py");
    match Command::new("python3")
        .arg("-B")
        .arg(&script)
        .arg(&bag)
        .output()
    {
        Ok(o) if o.status.success() => Some(bag),
        Ok(o) => {
            eprintln!(
                "fuzz_campaign: no rosbags seed ({}); the rosbag format is skipped",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            None
        }
        Err(e) => {
            eprintln!("fuzz_campaign: no python3 ({e}); the rosbag format is skipped");
            None
        }
    }
}

fn build_formats(
    root: &Path,
    dir: &Path,
    drive_text: &str,
    bag: Option<&Path>,
) -> Result<Vec<Format>, String> {
    let read = |p: PathBuf| std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()));
    let mut labelled = String::new();
    for (i, line) in drive_text.lines().enumerate() {
        let label = match i {
            0 => "terrain",
            i if i < 500 => "ASPHALT",
            _ => "SNOW",
        };
        labelled.push_str(&format!("{line},{label}\n"));
    }
    let mut mcaps = Vec::new();
    for (i, c) in [Compression::Zstd, Compression::Lz4, Compression::None]
        .into_iter()
        .enumerate()
    {
        let sub = dir.join(format!("seed-log-{i}"));
        std::fs::create_dir_all(&sub).map_err(|e| e.to_string())?;
        let mut log = LogWriter::create(LogWriterParams {
            dir: sub,
            chunk_bytes: 4096,
            compression: c,
            ..Default::default()
        })
        .map_err(|e| e.to_string())?;
        for (k, line) in drive_text.lines().skip(1).enumerate() {
            let v: Vec<f64> = line.split(',').filter_map(|x| x.parse().ok()).collect();
            if v.len() == 7 {
                let t = 1_000_000_000 + k as u64 * 10_000_000;
                log.write_imu_reading(t, [v[4], v[5], v[6]], [v[1], v[2], v[3]])
                    .map_err(|e| e.to_string())?;
            }
        }
        let files = log.finish().map_err(|e| e.to_string())?;
        mcaps.push(read(files[0].clone())?);
    }
    let mut formats = vec![
        Format {
            name: "csv",
            seeds: vec![drive_text.as_bytes().to_vec(), labelled.into_bytes()],
            text: true,
            case_name: "case.csv",
        },
        Format {
            name: "model",
            seeds: vec![read(root.join("models/default.json"))?],
            text: true,
            case_name: "case.json",
        },
        Format {
            name: "config",
            seeds: vec![read(root.join("terraind.toml"))?],
            text: true,
            case_name: "case.toml",
        },
        Format {
            name: "mcap",
            seeds: mcaps,
            text: false,
            case_name: "case.mcap",
        },
    ];
    if let Some(bag) = bag {
        formats.push(Format {
            name: "rosbag",
            seeds: vec![
                read(bag.join("metadata.yaml"))?,
                read(bag.join("bag.mcap"))?,
            ],
            text: true,
            case_name: "bag",
        });
    }
    Ok(formats)
}

fn run_format(
    c: &Arc<Campaign>,
    f: &Format,
    dir: &Path,
    n: u64,
    seed0: u64,
    jobs: usize,
) -> BTreeMap<Outcome, u64> {
    let next = AtomicU64::new(0);
    let counts = Mutex::new(BTreeMap::new());
    std::thread::scope(|s| {
        for j in 0..jobs.max(1) {
            let (next, counts) = (&next, &counts);
            let work = dir.join(format!("{}-{j}", f.name));
            s.spawn(move || {
                let _ = std::fs::create_dir_all(&work);
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let seed = seed0.wrapping_add(i);
                    let outcome = run_case(c, f, &work, seed);
                    if outcome.failed() {
                        keep_failure(c, f, &work, seed, outcome);
                    }
                    if let Ok(mut m) = counts.lock() {
                        *m.entry(outcome).or_insert(0) += 1;
                    }
                }
            });
        }
    });
    counts.into_inner().unwrap_or_default()
}

/// Writes the case of `seed` under `work` and returns its path.
fn write_case(c: &Campaign, f: &Format, work: &Path, seed: u64) -> std::io::Result<PathBuf> {
    let path = work.join(f.case_name);
    if f.name == "rosbag" {
        // A bag folder: its metadata.yaml mutated, or the MCAP it lists.
        let _ = std::fs::remove_dir_all(&path);
        std::fs::create_dir_all(&path)?;
        let (yaml, mcap) = (&f.seeds[0], &f.seeds[1]);
        if seed.is_multiple_of(2) {
            let text = String::from_utf8_lossy(yaml);
            std::fs::write(
                path.join("metadata.yaml"),
                terrain_fuzz::mutate_text(&text, seed, 1 << 20),
            )?;
            if let Some(m) = &c.bag_mcap {
                std::fs::copy(m, path.join("bag.mcap"))?;
            }
        } else {
            std::fs::write(path.join("metadata.yaml"), yaml)?;
            std::fs::write(
                path.join("bag.mcap"),
                terrain_fuzz::mutate_bytes(mcap, seed, 8 << 20),
            )?;
        }
        return Ok(path);
    }
    let s = &f.seeds[(seed % f.seeds.len() as u64) as usize];
    let bytes = if f.text {
        terrain_fuzz::mutate_text(&String::from_utf8_lossy(s), seed, 8 << 20)
    } else {
        terrain_fuzz::mutate_bytes(s, seed, 8 << 20)
    };
    std::fs::write(&path, bytes)?;
    Ok(path)
}

fn run_case(c: &Campaign, f: &Format, work: &Path, seed: u64) -> Outcome {
    let Ok(case) = write_case(c, f, work, seed) else {
        return Outcome::Other;
    };
    if c.in_process {
        in_process(c, f, &case)
    } else {
        spawned(c, f, &case, work)
    }
}

/// The `terraind` arguments of a case.
fn case_args(c: &Campaign, f: &Format, case: &Path) -> Vec<PathBuf> {
    let p = |s: &str| PathBuf::from(s);
    match f.name {
        "model" => vec![
            p("--replay"),
            c.drive.clone(),
            p("--model"),
            case.to_path_buf(),
        ],
        "config" => vec![
            p("--config"),
            case.to_path_buf(),
            p("--replay"),
            c.drive.clone(),
        ],
        // The rosbags seed has two Imu topics; the reader will not guess.
        "rosbag" => vec![
            p("--replay"),
            case.to_path_buf(),
            p("--model"),
            c.model.clone(),
            p("--topic"),
            p("/imu"),
        ],
        _ => vec![
            p("--replay"),
            case.to_path_buf(),
            p("--model"),
            c.model.clone(),
        ],
    }
}

fn spawned(c: &Campaign, f: &Format, case: &Path, work: &Path) -> Outcome {
    let out = Command::new("prlimit")
        .arg(format!("--as={}", c.mem_bytes))
        .arg("--")
        .arg("timeout")
        .arg("-s")
        .arg("KILL")
        .arg(format!("{}", c.timeout.as_secs_f64()))
        .arg(&c.terraind)
        .args(case_args(c, f, case))
        .current_dir(root())
        .env("TMPDIR", work)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output();
    let Ok(out) = out else {
        return Outcome::Other;
    };
    let stderr = String::from_utf8_lossy(&out.stderr);
    if c.show_errors && !out.status.success() {
        // The message a user would read, to check that it names the file,
        // the field and the value.
        eprintln!(
            "{}: {}",
            f.name,
            stderr.trim().lines().last().unwrap_or_default()
        );
    }
    let oom = stderr.contains("memory allocation of") || stderr.contains("capacity overflow");
    match out.status.code() {
        Some(0) => Outcome::Success,
        _ if stderr.contains("panicked") => Outcome::Panic,
        Some(1 | 2) if !stderr.trim().is_empty() => Outcome::CleanError,
        Some(101) => Outcome::Panic,
        // `timeout -s KILL` exits 128 + 9 when it killed the case.
        Some(137) => Outcome::Timeout,
        Some(c) if c > 128 && oom => Outcome::OutOfMemory,
        Some(c) if c > 128 => Outcome::Signal,
        None if oom => Outcome::OutOfMemory,
        None => Outcome::Signal,
        Some(_) => Outcome::Other,
    }
}

fn in_process(c: &Campaign, f: &Format, case: &Path) -> Outcome {
    let started = Instant::now();
    let result = std::panic::catch_unwind(AssertUnwindSafe(|| match f.name {
        "config" => {
            let text = std::fs::read_to_string(case).map_err(|e| e.to_string())?;
            let cfg = Config::from_toml_str(&text).map_err(|e| e.to_string())?;
            cfg.validate().map_err(|e| e.to_string())?;
            let model = cfg.model.clone().ok_or("no model")?;
            let mut job = ReplayJob::new(&c.drive, root().join(model));
            job.ingest = cfg.ingest.clone();
            run(&job, None).map(drop).map_err(|e| e.to_string())
        }
        "model" => run(&ReplayJob::new(&c.drive, case), None)
            .map(drop)
            .map_err(|e| e.to_string()),
        name => {
            let mut job = ReplayJob::new(case, &c.model);
            // The rosbags seed has two Imu topics, as in `case_args`.
            job.topic = (name == "rosbag").then(|| "/imu".to_string());
            run(&job, None).map(drop).map_err(|e| e.to_string())
        }
    }));
    if started.elapsed() > c.timeout {
        return Outcome::Timeout;
    }
    match result {
        Ok(Ok(())) => Outcome::Success,
        Ok(Err(msg)) if !msg.is_empty() => Outcome::CleanError,
        Ok(Err(_)) => Outcome::Other,
        Err(_) => Outcome::Panic,
    }
}

fn keep_failure(c: &Campaign, f: &Format, work: &Path, seed: u64, outcome: Outcome) {
    let from = work.join(f.case_name);
    let to = c
        .failures
        .join(format!("{}-{seed}-{outcome:?}-{}", f.name, f.case_name));
    eprintln!(
        "fuzz_campaign: {} seed {seed}: {outcome:?} (kept as {})",
        f.name,
        to.display()
    );
    if from.is_dir() {
        let _ = std::fs::create_dir_all(&to);
        for name in ["metadata.yaml", "bag.mcap"] {
            let _ = std::fs::copy(from.join(name), to.join(name));
        }
    } else {
        let _ = std::fs::copy(from, to);
    }
}

fn print_table(rows: &[(&str, BTreeMap<Outcome, u64>, f64)], per_format: u64) {
    println!();
    println!(
        "| format | inputs | success | clean error | panic | out of memory | signal | timeout | other | cases/s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let mut total = BTreeMap::new();
    let mut total_secs = 0.0;
    for (name, counts, secs) in rows {
        let n: u64 = counts.values().sum();
        let cells: Vec<String> = OUTCOMES
            .iter()
            .map(|o| counts.get(o).copied().unwrap_or(0).to_string())
            .collect();
        println!(
            "| {name} | {n} | {} | {:.0} |",
            cells.join(" | "),
            n as f64 / secs.max(1e-9)
        );
        for (o, k) in counts {
            *total.entry(*o).or_insert(0) += k;
        }
        total_secs += secs;
    }
    let n: u64 = total.values().sum();
    let cells: Vec<String> = OUTCOMES
        .iter()
        .map(|o| total.get(o).copied().unwrap_or(0).to_string())
        .collect();
    println!(
        "| all | {n} | {} | {:.0} |",
        cells.join(" | "),
        n as f64 / total_secs.max(1e-9)
    );
    let failed: u64 = total
        .iter()
        .filter(|(o, _)| o.failed())
        .map(|(_, k)| k)
        .sum();
    println!();
    println!("{failed} failing cases of {n} ({per_format} per format requested)");
}
