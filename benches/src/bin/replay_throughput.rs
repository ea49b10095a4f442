//! Replay throughput: IMU samples per second through `terraind --replay`'s
//! code (checks, framing, features, classifier, Bayes filter), on one core
//! (the replay is single-threaded; the MCAP writer compresses on the
//! calling thread), MCAP in; out to nothing, CSV, MCAP (zstd, lz4); and the
//! Python pipeline (mcap + numpy + scikit-learn) on the same log.
//!
//! ```text
//! cargo build --release -p terraind -p terrain-benches
//! taskset -c 0 target/release/replay_throughput [--samples 2000000] [--repeat 3] [--python 1]
//!                                               [--wheel-every 0]
//! ```
//! The input is the bundled BorealTC runs, concatenated and repeated into
//! one continuous 100 Hz log of `--samples` messages (zstd, 1 MiB chunks).
//! `--wheel-every N` (N > 0) also writes a two-sided wheel reading on
//! `/joint_states` after every N-th sample (15: BorealTC's ≈ 6.5 Hz), which
//! the replay reads with the IMU and gives to the engine.

use std::process::{Command, ExitCode};
use std::time::Instant;

use terrain_benches::*;
use terrain_daemon::config::Compression;
use terrain_daemon::replay::{ReplayJob, ReplayOutput, run};

fn main() -> ExitCode {
    let n: usize = arg("--samples", 2_000_000);
    let repeat: usize = arg("--repeat", 3);
    let python: u32 = arg("--python", 1);
    let wheel_every: usize = arg("--wheel-every", 0);
    let result = (|| {
        let dir = scratch("replay")?;
        let model = train_model(&dir, 100)?;
        let t = Instant::now();
        let input_dir = dir.join("in");
        std::fs::create_dir_all(&input_dir).map_err(|e| e.to_string())?;
        let mut w = terrain_log::LogWriter::create(terrain_log::LogWriterParams {
            dir: input_dir,
            rotate_bytes: None,
            rotate_after: None,
            ..Default::default()
        })
        .map_err(|e| e.to_string())?;
        let mut wheels = 0u64;
        for (i, s) in stream(n)?.into_iter().enumerate() {
            w.write_imu_reading(s.timestamp_ns, s.accel, s.gyro)
                .map_err(|e| e.to_string())?;
            if wheel_every > 0 && i % wheel_every == 0 {
                let v = 0.5 + (i % 100) as f64 * 1e-3;
                let t = s.timestamp_ns + 1_000_000;
                w.write_wheel_reading(&terrain_log::WheelRecord {
                    timestamp_ns: t,
                    log_time_ns: t,
                    velocity: [v, v - 0.01, 0.0, 0.0],
                    effort: [3.0, 2.5, 0.0, 0.0],
                    n_wheels: 2,
                    velocity_valid: true,
                    effort_valid: true,
                    by_name: true,
                })
                .map_err(|e| e.to_string())?;
                wheels += 1;
            }
        }
        let input = w.finish().map_err(|e| e.to_string())?.remove(0);
        let bytes = std::fs::metadata(&input).map(|m| m.len()).unwrap_or(0);
        println!(
            "input: {} samples and {wheels} wheel readings in {} ({:.1} MB), written in {:.2} s",
            n,
            input.display(),
            bytes as f64 / 1e6,
            t.elapsed().as_secs_f64()
        );
        let outputs: Vec<(&str, ReplayOutput, Compression)> = vec![
            ("MCAP in -> timeline", ReplayOutput::None, Compression::Zstd),
            (
                "MCAP in -> CSV",
                ReplayOutput::Csv(dir.join("out.csv")),
                Compression::Zstd,
            ),
            (
                "MCAP in -> MCAP zstd",
                ReplayOutput::Mcap(dir.join("out.mcap")),
                Compression::Zstd,
            ),
            (
                "MCAP in -> MCAP lz4",
                ReplayOutput::Mcap(dir.join("out-lz4.mcap")),
                Compression::Lz4,
            ),
        ];
        let mut best_timeline = 0.0f64;
        for (what, output, compression) in outputs {
            let mut rates = Vec::new();
            for _ in 0..repeat {
                let mut job = ReplayJob::new(&input, &model);
                job.output = output.clone();
                job.compression = compression;
                // Each repeat writes the same output again (as `--force`).
                job.overwrite = terrain_eval::output_file::Overwrite::Replace;
                let r = run(&job, None).map_err(|e| e.to_string())?;
                if r.samples != n as u64 || r.wheel.accepted != wheels {
                    return Err(format!(
                        "{what}: {} samples and {} wheel readings replayed, expected {n} and {wheels}",
                        r.samples, r.wheel.accepted
                    ));
                }
                rates.push(r.samples_per_second());
            }
            rates.sort_by(f64::total_cmp);
            let median = rates[rates.len() / 2];
            if what.ends_with("timeline") {
                best_timeline = median;
            }
            println!(
                "{what:<22} median {:.2} M samples/s (min {:.2}, max {:.2}; {repeat} runs)",
                median / 1e6,
                rates[0] / 1e6,
                rates[rates.len() - 1] / 1e6
            );
        }
        if python != 0 {
            let script = root().join("benches/python/replay_pipeline.py");
            let classes = dir.join("python-classes.txt");
            let o = Command::new("python3")
                .arg(&script)
                .arg(&input)
                .arg(&model)
                .arg(&classes)
                .output()
                .map_err(|e| format!("python3: {e}"))?;
            if !o.status.success() {
                return Err(format!(
                    "{}: {}",
                    script.display(),
                    String::from_utf8_lossy(&o.stderr)
                ));
            }
            let text = String::from_utf8_lossy(&o.stdout);
            let rate: f64 = text
                .split("\"samples_per_s\": ")
                .nth(1)
                .and_then(|s| s.split([',', '}']).next())
                .and_then(|s| s.trim().parse().ok())
                .unwrap_or(0.0);
            println!("python (mcap + numpy + scikit-learn): {}", text.trim());
            // Same work: the per-window classes agree with ours.
            let ours = dir.join("out.csv");
            let ours = std::fs::read_to_string(&ours).map_err(|e| e.to_string())?;
            let theirs = std::fs::read_to_string(&classes).map_err(|e| e.to_string())?;
            let names = terrain_filter::model::Model::load(&model)
                .map_err(|e| e.to_string())?
                .class_names;
            let ours: Vec<&str> = ours
                .lines()
                .skip(1)
                .map(|l| l.split(',').nth(2).unwrap_or(""))
                .collect();
            let agree = ours
                .iter()
                .zip(theirs.lines())
                .filter(|(a, b)| {
                    b.parse::<usize>()
                        .ok()
                        .and_then(|i| names.get(i))
                        .is_some_and(|n| n == *a)
                })
                .count();
            println!(
                "python windows agreeing with terraind's per-window class: {agree} / {}",
                ours.len()
            );
            if rate > 0.0 {
                println!(
                    "terraind (MCAP in -> timeline) / python: {:.0}x",
                    best_timeline / rate
                );
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
        Ok::<(), String>(())
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("replay_throughput: {e}");
            ExitCode::FAILURE
        }
    }
}
