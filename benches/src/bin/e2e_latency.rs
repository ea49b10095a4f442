//! End-to-end latency: from the publish of the window-completing IMU sample
//! to the receipt of its estimate in this (separate) process, through a
//! `terraind` child process, for each wait strategy.
//!
//! The model frames windows of 128 samples with hop 1, so every sample
//! completes a window and each round trip times one full window (framing,
//! features, z-score, classifier, Bayes filter, publish, notify). Ping-pong:
//! the next sample is published once the previous estimate arrived, so the
//! numbers are latency, not queueing. The client spins on `receive()` for
//! busy-poll and sleep, and blocks on the estimate event service for event
//! (`--client spin|block` overrides).
//!
//! ```text
//! cargo build --release -p terraind -p terrain-benches
//! target/release/e2e_latency [--windows 100000] [--wait all|busy-poll|sleep|event]
//!                             [--client auto|spin|block]
//! ```
//! Prints, per strategy, the end-to-end p50/p99/p99.9/max and the daemon's
//! own latency (sample received → estimate published, the `latency_ns` field).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use iceoryx2::service::port_factory::PortFactory as _;
use terrain_benches::*;
use terrain_daemon::config::{ServiceLimits, ServiceNames};
use terrain_daemon::services::{self, NotifyingPublisher};

fn run_strategy(
    strategy: &str,
    model: &std::path::Path,
    windows: usize,
    client: &str,
) -> Result<(), String> {
    let base = format!("terrain-bench/e2e/{}/{strategy}", std::process::id());
    let names = ServiceNames::with_base(&base);
    let limits = ServiceLimits::default();
    let daemon = DaemonProcess::serve(model, &base, strategy, None)?;
    let node =
        services::node(&format!("bench-e2e-{}", std::process::id())).map_err(|e| e.to_string())?;
    let imu = services::imu_service(&node, &names.imu, &limits).map_err(|e| e.to_string())?;
    let imu_event =
        services::event_service(&node, &names.imu_event, &limits).map_err(|e| e.to_string())?;
    let publisher =
        NotifyingPublisher::new(&imu, &imu_event, &names.imu).map_err(|e| e.to_string())?;
    if !wait_until(Duration::from_secs(20), || {
        imu.dynamic_config().number_of_subscribers() > 0
    }) {
        return Err("the daemon did not subscribe".into());
    }
    let mut sub = None;
    wait_until(Duration::from_secs(20), || {
        sub = services::estimate_subscriber(&node, &names, &limits, 16).ok();
        sub.is_some()
    });
    let (sub, _) = sub.ok_or("no estimate service")?;
    publisher.update_connections().map_err(|e| e.to_string())?;
    std::thread::sleep(Duration::from_millis(100));

    let warmup = 2_000;
    let samples = stream(127 + warmup + windows)?;
    let blocking = match client {
        "spin" => false,
        "block" => true,
        _ => strategy == "event",
    };
    let mut e2e = histogram();
    let mut inside = histogram();
    let mut lost = 0u64;
    for (i, s) in samples.iter().enumerate() {
        let t0 = Instant::now();
        publisher.publish(*s, true).map_err(|e| e.to_string())?;
        if i < 127 {
            continue;
        }
        let estimate = loop {
            match sub.try_receive().map_err(|e| e.to_string())? {
                Some(e) if e.window_end_ns == s.timestamp_ns => break Some(e),
                Some(_) => continue,
                None if t0.elapsed() > Duration::from_secs(1) => break None,
                None if blocking => sub
                    .wait(Duration::from_millis(100))
                    .map_err(|e| e.to_string())?,
                None => std::hint::spin_loop(),
            }
        };
        let t1 = Instant::now();
        let Some(estimate) = estimate else {
            lost += 1;
            continue;
        };
        if i >= 127 + warmup {
            e2e.saturating_record((t1 - t0).as_nanos() as u64);
            inside.saturating_record(estimate.latency_ns.max(10));
        }
    }
    let code = daemon.stop();
    let how = if blocking {
        "client blocks"
    } else {
        "client spins"
    };
    println!("{strategy:>9}: end-to-end {} ({how})", percentiles(&e2e));
    println!(
        "{:>9}  daemon     {} (lost {lost}, daemon exit {code:?})",
        "",
        percentiles(&inside)
    );
    Ok(())
}

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let windows: usize = arg("--windows", 100_000);
    let wait: String = arg("--wait", "all".to_string());
    let client: String = arg("--client", "auto".to_string());
    let strategies: Vec<&str> = match wait.as_str() {
        "all" => vec!["busy-poll", "sleep", "event"],
        one => vec![one],
    };
    let result = (|| {
        let dir = scratch("e2e")?;
        let model = train_model(&dir, 1)?;
        println!(
            "e2e latency, {windows} windows per strategy (window 128, hop 1, GMM on az+ax LB); {} CPUs",
            std::thread::available_parallelism().map_or(0, |n| n.get())
        );
        for s in strategies {
            run_strategy(s, &model, windows, &client)?;
        }
        let _ = std::fs::remove_dir_all(&dir);
        Ok::<(), String>(())
    })();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("e2e_latency: {e}");
            ExitCode::FAILURE
        }
    }
}
