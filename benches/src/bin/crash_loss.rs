//! Data lost when a recording daemon is SIGKILLed mid-stream (issue 15,
//! target "≤ 0.2 s of samples lost by default, over ≥ 20 trials; 100 % of
//! the complete chunks recovered").
//!
//! Each trial starts a recording `terraind` (default configuration, so the
//! default 200 ms chunk flush), publishes the bundled drive at `--rate` from
//! this process, and SIGKILLs the daemon at a seeded moment 2–6 s in while
//! samples keep coming. The killed file is then recovered with
//! `terrain_log::recover` (what `terraind log recover` runs). Lost = samples
//! published before the kill − IMU messages in the recovered file, in
//! seconds at the publish rate; it includes what was still in flight in
//! shared memory and the daemon's recorder queue, i.e. everything a user
//! would miss. The recovered file must hold exactly the messages of the
//! complete chunks that a truncation-tolerant reader finds in the killed
//! file.
//!
//! ```text
//! cargo build --release -p terraind -p terrain-benches
//! target/release/crash_loss [--trials 20] [--rate 100] [--seed 0]
//! ```

use std::process::ExitCode;
use std::time::{Duration, Instant};

use iceoryx2::service::port_factory::PortFactory as _;
use rand::{Rng, SeedableRng};
use terrain_benches::*;
use terrain_daemon::config::{ServiceLimits, ServiceNames};
use terrain_daemon::services::{self, NotifyingPublisher};
use terrain_log::{LogReader, ReadOptions, RecoverOptions, recover};

/// One trial's counts.
struct Trial {
    published: u64,
    in_chunks: u64,
    recovered: u64,
}

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let trials: usize = arg("--trials", 20);
    let rate: f64 = arg("--rate", 100.0);
    let seed: u64 = arg("--seed", 0);
    let result = (|| {
        let dir = scratch("crash-loss")?;
        let model = train_model(&dir, 100)?;
        let samples = stream((7.0 * rate) as usize)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        println!(
            "| trial | kill after (s) | published | in complete chunks | recovered | lost | lost (s) |"
        );
        println!("|---|---|---|---|---|---|---|");
        let mut results = Vec::new();
        for t in 0..trials {
            let kill_after = rng.random_range(2.0..6.0);
            let r = trial(&dir, &model, t, &samples, rate, kill_after)?;
            let lost = r.published.saturating_sub(r.recovered);
            println!(
                "| {t} | {kill_after:.2} | {} | {} | {} | {lost} | {:.3} |",
                r.published,
                r.in_chunks,
                r.recovered,
                lost as f64 / rate
            );
            results.push(r);
        }
        let mut lost_s: Vec<f64> = results
            .iter()
            .map(|r| r.published.saturating_sub(r.recovered) as f64 / rate)
            .collect();
        lost_s.sort_by(f64::total_cmp);
        let all_chunks = results.iter().all(|r| r.recovered == r.in_chunks);
        println!();
        println!(
            "{trials} trials at {rate} Hz: lost median {:.3} s, max {:.3} s (target ≤ 0.2 s: {}); complete chunks recovered: {}",
            lost_s[lost_s.len() / 2],
            lost_s[lost_s.len() - 1],
            if lost_s[lost_s.len() - 1] <= 0.2 {
                "met"
            } else {
                "missed"
            },
            if all_chunks { "100 %" } else { "NOT all" }
        );
        Ok::<_, String>(())
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("crash_loss: {e}");
            ExitCode::FAILURE
        }
    }
}

fn trial(
    dir: &std::path::Path,
    model: &std::path::Path,
    t: usize,
    samples: &[terrain_msgs::ImuSample],
    rate: f64,
    kill_after: f64,
) -> Result<Trial, String> {
    let rec = dir.join(format!("rec-{t}"));
    let base = format!("terrain-bench/crash/{}/{t}", std::process::id());
    let names = ServiceNames::with_base(&base);
    let limits = ServiceLimits::default();
    let mut daemon = DaemonProcess::serve(model, &base, "event", Some(rec.as_path()))?;
    let node = services::node(&format!("bench-crash-{}-{t}", std::process::id()))
        .map_err(|e| e.to_string())?;
    let imu = services::imu_service(&node, &names.imu, &limits).map_err(|e| e.to_string())?;
    let ev =
        services::event_service(&node, &names.imu_event, &limits).map_err(|e| e.to_string())?;
    let publisher = NotifyingPublisher::new(&imu, &ev, &names.imu).map_err(|e| e.to_string())?;
    if !wait_until(Duration::from_secs(20), || {
        imu.dynamic_config().number_of_subscribers() > 0
    }) {
        return Err("the daemon did not subscribe".into());
    }
    publisher.update_connections().map_err(|e| e.to_string())?;

    let period = Duration::from_secs_f64(1.0 / rate);
    let t0 = Instant::now();
    let kill_at = t0 + Duration::from_secs_f64(kill_after);
    let mut published = 0u64;
    let mut killed = false;
    for (i, s) in samples.iter().enumerate() {
        let due = t0 + period.mul_f64(i as f64);
        while Instant::now() < due {
            std::thread::sleep(Duration::from_micros(200));
        }
        if !killed && Instant::now() >= kill_at {
            // SIGKILL between two samples, the stream going on.
            daemon.child.kill().map_err(|e| e.to_string())?;
            let _ = daemon.child.wait();
            killed = true;
        }
        if killed {
            // Samples after the kill reach no one; a few more keep the
            // kill mid-stream rather than at the end.
            if i as f64 >= (kill_after + 0.2) * rate {
                break;
            }
            continue;
        }
        publisher.publish(*s, true).map_err(|e| e.to_string())?;
        published += 1;
    }

    let mut files: Vec<_> = std::fs::read_dir(&rec)
        .map_err(|e| format!("{}: {e}", rec.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    files.sort();
    let [killed_file] = files.as_slice() else {
        return Err(format!(
            "{}: expected one recording, found {files:?}",
            rec.display()
        ));
    };
    let lenient = ReadOptions {
        allow_truncated: true,
        ..ReadOptions::default()
    };
    let count = |path: &std::path::Path, options: &ReadOptions| -> Result<u64, String> {
        let log = LogReader::open(path, options).map_err(|e| e.to_string())?;
        Ok(log.imu(None).map_err(|e| e.to_string())?.flatten().count() as u64)
    };
    let in_chunks = count(killed_file, &lenient)?;
    let out = dir.join(format!("recovered-{t}.mcap"));
    recover(killed_file, &out, &RecoverOptions { force: true }).map_err(|e| e.to_string())?;
    let recovered = count(&out, &ReadOptions::default())?;
    Ok(Trial {
        published,
        in_chunks,
        recovered,
    })
}
