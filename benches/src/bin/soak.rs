//! Bounded soak at 10× the nominal sample rate, with the daemon's RSS idle
//! and under load: an IMU publisher in this process sends `--rate` samples/s
//! (default 1000 = 10 × 100 Hz) for `--seconds` to a recording `terraind`
//! child; then SIGTERM, and the recording is read back: every published
//! sample must be in it (nothing lost between ingest and recorder), and
//! every fault counter of the last status must be 0.
//!
//! ```text
//! cargo build --release -p terraind -p terrain-benches
//! target/release/soak [--seconds 60] [--rate 1000] [--burst-seconds 5]
//! ```
//! After the paced soak, a burst phase publishes as fast as possible (the
//! daemon may then lose samples before ingest, counted as fault_seq_lost;
//! that phase measures RSS under maximal load and is not part of the
//! no-loss check).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use iceoryx2::service::port_factory::PortFactory as _;
use terrain_benches::*;
use terrain_daemon::config::{ServiceLimits, ServiceNames};
use terrain_daemon::services::{self, NotifyingPublisher};
use terrain_log::{LogReader, ReadOptions, StatusRecord};

fn mib(kib: u64) -> f64 {
    kib as f64 / 1024.0
}

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let seconds: f64 = arg("--seconds", 60.0);
    let rate: f64 = arg("--rate", 1000.0);
    let burst: f64 = arg("--burst-seconds", 5.0);
    let result = (|| {
        let dir = scratch("soak")?;
        let model = train_model(&dir, 100)?;
        let rec = dir.join("rec");
        let base = format!("terrain-bench/soak/{}", std::process::id());
        let names = ServiceNames::with_base(&base);
        let limits = ServiceLimits::default();
        let daemon = DaemonProcess::serve(&model, &base, "event", Some(rec.as_path()))?;
        let node = services::node(&format!("bench-soak-{}", std::process::id()))
            .map_err(|e| e.to_string())?;
        let imu = services::imu_service(&node, &names.imu, &limits).map_err(|e| e.to_string())?;
        let ev =
            services::event_service(&node, &names.imu_event, &limits).map_err(|e| e.to_string())?;
        let publisher =
            NotifyingPublisher::new(&imu, &ev, &names.imu).map_err(|e| e.to_string())?;
        if !wait_until(Duration::from_secs(20), || {
            imu.dynamic_config().number_of_subscribers() > 0
        }) {
            return Err("the daemon did not subscribe".into());
        }
        publisher.update_connections().map_err(|e| e.to_string())?;
        std::thread::sleep(Duration::from_secs(2));
        let (idle, _) = daemon.rss_kib();

        let total = (seconds * rate) as usize;
        let burst_n = (burst * 200_000.0) as usize;
        let samples = stream(total + burst_n)?;
        let period = Duration::from_secs_f64(1.0 / rate);
        let t0 = Instant::now();
        let mut load_max = 0;
        let mut next_probe = t0;
        for (i, s) in samples[..total].iter().enumerate() {
            let due = t0 + period.mul_f64(i as f64);
            loop {
                let now = Instant::now();
                if now >= due {
                    break;
                }
                if due - now > Duration::from_micros(300) {
                    std::thread::sleep(Duration::from_micros(200));
                }
            }
            publisher.publish(*s, true).map_err(|e| e.to_string())?;
            if Instant::now() >= next_probe {
                load_max = load_max.max(daemon.rss_kib().0);
                next_probe += Duration::from_secs(1);
            }
        }
        let soak_s = t0.elapsed().as_secs_f64();
        std::thread::sleep(Duration::from_secs(2));
        let (after_soak, _) = daemon.rss_kib();
        let published = total as u64;

        // Burst: as fast as possible.
        let tb = Instant::now();
        let mut burst_max = 0;
        for (k, s) in samples[total..].iter().enumerate() {
            publisher.publish(*s, true).map_err(|e| e.to_string())?;
            if k % 50_000 == 0 {
                burst_max = burst_max.max(daemon.rss_kib().0);
            }
        }
        let burst_s = tb.elapsed().as_secs_f64();
        std::thread::sleep(Duration::from_secs(2));
        let (end, peak) = daemon.rss_kib();
        let code = daemon.stop();

        // Read the recording back.
        let mut imu_count = 0u64;
        let mut imu_soak = 0u64;
        let soak_end_ns = total as u64 * 10_000_000;
        let mut statuses: Vec<StatusRecord> = Vec::new();
        let mut files = std::fs::read_dir(&rec)
            .map_err(|e| e.to_string())?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .collect::<Vec<_>>();
        files.sort();
        for f in &files {
            let log = LogReader::open(f, &ReadOptions::default()).map_err(|e| e.to_string())?;
            for r in log.imu(None).map_err(|e| e.to_string())?.flatten() {
                imu_count += 1;
                imu_soak += u64::from(r.timestamp_ns < soak_end_ns);
            }
            statuses.extend(
                log.json::<StatusRecord>(terrain_log::STATUS_TOPIC)
                    .map_err(|e| e.to_string())?
                    .filter_map(|r| r.ok().map(|r| r.1)),
            );
        }
        // The status right after the soak phase (before the burst).
        let soak_status = statuses
            .iter()
            .rev()
            .find(|s| s.samples_in == published)
            .copied()
            .unwrap_or_default();
        let last = statuses.last().copied().unwrap_or_default();
        let during: Vec<&StatusRecord> = statuses
            .iter()
            .filter(|s| s.samples_in <= published)
            .collect();
        let p99_max = during.iter().map(|s| s.latency_p99_ns).max().unwrap_or(0);
        let lat_max = during.iter().map(|s| s.latency_max_ns).max().unwrap_or(0);
        let mut p50s: Vec<u64> = during
            .iter()
            .filter(|s| s.interval_windows > 0)
            .map(|s| s.latency_p50_ns)
            .collect();
        p50s.sort_unstable();
        let p50_median = p50s.get(p50s.len() / 2).copied().unwrap_or(0);
        let win_p99 = during
            .iter()
            .map(|s| s.window_time_p99_ns)
            .max()
            .unwrap_or(0);
        println!(
            "soak: {published} samples at {rate} Hz in {soak_s:.1} s; daemon ingested {} (at the end of the soak), faults: non-finite {} backwards {} duplicate {} gap {} drift {} flags {} seq-lost {} publish {} queue-full {} write {}",
            soak_status.samples_in,
            soak_status.fault_non_finite,
            soak_status.fault_time_backwards,
            soak_status.fault_duplicate,
            soak_status.fault_gap,
            soak_status.fault_rate_drift,
            soak_status.fault_invalid_flags,
            soak_status.fault_seq_lost,
            soak_status.fault_publish,
            soak_status.fault_recorder_queue_full,
            soak_status.fault_recorder_write
        );
        println!(
            "soak: estimates {} (degraded {}), recorder queue high-water {} of {}; per-second status: latency p50 (median over intervals) {:.1} µs, p99 ≤ {:.1} µs, max {:.1} µs, window time p99 ≤ {:.1} µs",
            soak_status.estimates_out,
            soak_status.estimates_degraded,
            soak_status.recorder_queue_hwm,
            soak_status.recorder_queue_capacity,
            p50_median as f64 / 1e3,
            p99_max as f64 / 1e3,
            lat_max as f64 / 1e3,
            win_p99 as f64 / 1e3
        );
        println!(
            "soak: {imu_soak} of the {published} soak samples are in the recording: lost between publisher and recorder: {}",
            published as i64 - imu_soak as i64
        );
        println!(
            "burst: {} samples in {burst_s:.2} s ({:.0} k/s); daemon ingested {} in total, lost before ingest {} (counted), recorder queue full {}",
            samples.len() - total,
            (samples.len() - total) as f64 / burst_s / 1e3,
            last.samples_in,
            last.fault_seq_lost,
            last.fault_recorder_queue_full
        );
        let recorded_expected = last.samples_in;
        println!(
            "recording (soak + burst): {} files, {imu_count} IMU messages; daemon ingested {recorded_expected}; dropped at the full recorder queue (counted): {}",
            files.len(),
            recorded_expected as i64 - imu_count as i64
        );
        println!(
            "RSS: idle {:.1} MiB, under 10x load max {:.1} MiB, after soak {:.1} MiB, under burst max {:.1} MiB, end {:.1} MiB, peak (VmHWM) {:.1} MiB; daemon exit {code:?}",
            mib(idle),
            mib(load_max),
            mib(after_soak),
            mib(burst_max),
            mib(end),
            mib(peak)
        );
        let soak_faults = soak_status.fault_non_finite
            + soak_status.fault_time_backwards
            + soak_status.fault_duplicate
            + soak_status.fault_gap
            + soak_status.fault_rate_drift
            + soak_status.fault_invalid_flags
            + soak_status.fault_seq_lost
            + soak_status.fault_publish
            + soak_status.fault_recorder_queue_full
            + soak_status.fault_recorder_write;
        if soak_status.samples_in != published || soak_faults != 0 || imu_soak != published {
            return Err("the soak lost samples or counted faults (see above)".into());
        }
        let _ = std::fs::remove_dir_all(&dir);
        Ok::<(), String>(())
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("soak: {e}");
            ExitCode::FAILURE
        }
    }
}
