//! An IMU process for the multi-process tests: publishes the samples of an
//! IMU CSV file on the terrain IMU service (and notifies its event service),
//! optionally with injected faults.
//!
//! ```text
//! imu-publisher --base BASE --csv FILE [--rate HZ] [--from I] [--to I]
//!               [--seq-start N] [--time-offset-ns N] [--faults SPEC] [--no-notify]
//!               [--wheel-every N [--wheel-until I] [--wheel-nan K]]
//! ```
//!
//! `--wheel-every N` also publishes a `WheelState` on the wheel service
//! after every N-th sample (a wheel process in the same test process):
//! reading k (k = 0, 1, …) has `seq` k, the timestamp of the sample it
//! follows + 1 ms, and the values of [`wheel_reading`]; `--wheel-until I`
//! stops the wheel stream at sample I while the IMU goes on (a wheel process
//! that died); `--wheel-nan K` makes reading K's left velocity NaN. Prints
//! `wheel N` (readings sent) on a second line then.
//!
//! `--rate 0` publishes as fast as possible (default 2000 Hz). The publisher
//! waits (up to 20 s) for a subscriber before the first sample, since the IMU
//! service keeps no history. `--faults` is a comma-separated list applied by
//! sample index: `nan:A-B` (az NaN), `dup:I` (sample I repeats the previous
//! timestamp), `back:I` (timestamp 1 s earlier), `gap:A-B` (not published),
//! `noflags:I` (valid flags cleared), `far:I` (timestamp 2⁶³ ns, beyond any
//! ROS stamp). Prints `published N` at the end.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use iceoryx2::service::port_factory::PortFactory as _;
use terrain_daemon::config::{ServiceLimits, ServiceNames, WheelConfig};
use terrain_msgs::{ImuSample, WheelState};
use terrain_tests::wheel_reading;

#[derive(Default)]
struct Faults {
    nan: Vec<(usize, usize)>,
    gap: Vec<(usize, usize)>,
    dup: Vec<usize>,
    back: Vec<usize>,
    noflags: Vec<usize>,
    far: Vec<usize>,
}

fn range(v: &str) -> Result<(usize, usize), String> {
    let (a, b) = v.split_once('-').unwrap_or((v, v));
    let p = |x: &str| x.parse::<usize>().map_err(|e| format!("{v}: {e}"));
    Ok((p(a)?, p(b)?))
}

fn parse_faults(spec: &str) -> Result<Faults, String> {
    let mut f = Faults::default();
    for item in spec.split(',').filter(|s| !s.is_empty()) {
        let (kind, v) = item
            .split_once(':')
            .ok_or_else(|| format!("{item}: KIND:INDEX"))?;
        match kind {
            "nan" => f.nan.push(range(v)?),
            "gap" => f.gap.push(range(v)?),
            "dup" => f.dup.push(range(v)?.0),
            "back" => f.back.push(range(v)?.0),
            "far" => f.far.push(range(v)?.0),
            "noflags" => f.noflags.push(range(v)?.0),
            other => return Err(format!("unknown fault {other:?}")),
        }
    }
    Ok(f)
}

fn run() -> Result<(u64, Option<u64>), String> {
    let mut args = std::env::args().skip(1);
    let (mut base, mut csv, mut rate, mut from, mut to) = (None, None, 2000.0, 0usize, usize::MAX);
    let (mut seq_start, mut offset, mut faults, mut notify) = (0u64, 0u64, Faults::default(), true);
    let (mut wheel_every, mut wheel_until, mut wheel_nan) = (0usize, usize::MAX, u64::MAX);
    while let Some(a) = args.next() {
        let mut val = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--base" => base = Some(val()?),
            "--csv" => csv = Some(val()?),
            "--rate" => rate = val()?.parse().map_err(|e| format!("--rate: {e}"))?,
            "--from" => from = val()?.parse().map_err(|e| format!("--from: {e}"))?,
            "--to" => to = val()?.parse().map_err(|e| format!("--to: {e}"))?,
            "--seq-start" => seq_start = val()?.parse().map_err(|e| format!("--seq-start: {e}"))?,
            "--time-offset-ns" => {
                offset = val()?
                    .parse()
                    .map_err(|e| format!("--time-offset-ns: {e}"))?
            }
            "--faults" => faults = parse_faults(&val()?)?,
            "--no-notify" => notify = false,
            "--wheel-every" => {
                wheel_every = val()?.parse().map_err(|e| format!("--wheel-every: {e}"))?
            }
            "--wheel-until" => {
                wheel_until = val()?.parse().map_err(|e| format!("--wheel-until: {e}"))?
            }
            "--wheel-nan" => wheel_nan = val()?.parse().map_err(|e| format!("--wheel-nan: {e}"))?,
            other => return Err(format!("unknown argument {other}")),
        }
    }
    let base = base.ok_or("--base is required")?;
    let csv = csv.ok_or("--csv is required")?;
    let data = terrain_eval::dataset::read_imu_csv(std::path::Path::new(&csv))
        .map_err(|e| e.to_string())?;
    let names = ServiceNames::with_base(&base);
    let limits = ServiceLimits::default();
    let node = terrain_daemon::services::node(&format!("imu-publisher-{}", std::process::id()))
        .map_err(|e| e.to_string())?;
    let service = terrain_daemon::services::imu_service(&node, &names.imu, &limits)
        .map_err(|e| e.to_string())?;
    let event = terrain_daemon::services::event_service(&node, &names.imu_event, &limits)
        .map_err(|e| e.to_string())?;
    let publisher = terrain_daemon::services::NotifyingPublisher::new(&service, &event, &names.imu)
        .map_err(|e| e.to_string())?;
    let wheels = if wheel_every > 0 {
        let p = terrain_daemon::services::wheel_publisher(
            &node,
            &names,
            &WheelConfig::default(),
            &limits,
        )
        .map_err(|e| e.to_string())?;
        p.update_connections().map_err(|e| e.to_string())?;
        Some(p)
    } else {
        None
    };
    let mut wheel_sent = 0u64;
    let start = Instant::now();
    while service.dynamic_config().number_of_subscribers() == 0 {
        if start.elapsed() > Duration::from_secs(20) {
            return Err("no subscriber on the IMU service after 20 s".into());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    // Let the subscriber see this publisher before the first sample.
    publisher.update_connections().map_err(|e| e.to_string())?;
    std::thread::sleep(Duration::from_millis(50));

    let in_any = |ranges: &[(usize, usize)], i| ranges.iter().any(|&(a, b)| a <= i && i <= b);
    let period = (rate > 0.0).then(|| Duration::from_secs_f64(1.0 / rate));
    let t0 = Instant::now();
    let mut sent = 0u64;
    let mut last_t = 0u64;
    let to = to.min(data.samples.len());
    for (k, i) in (from..to).enumerate() {
        if in_any(&faults.gap, i) {
            continue;
        }
        let r = &data.samples[i];
        let mut s = ImuSample::new(
            r.timestamp_ns + offset,
            seq_start + k as u64,
            r.accel,
            r.gyro,
        );
        if in_any(&faults.nan, i) {
            s.accel[2] = f64::NAN;
        }
        if faults.dup.contains(&i) {
            s.timestamp_ns = last_t;
        }
        if faults.back.contains(&i) {
            s.timestamp_ns = s.timestamp_ns.saturating_sub(1_000_000_000);
        }
        if faults.far.contains(&i) {
            s.timestamp_ns = 1 << 63;
        }
        if faults.noflags.contains(&i) {
            s.flags = 0;
        }
        if let Some(p) = period {
            let due = t0 + p * sent as u32;
            while Instant::now() < due {
                std::hint::spin_loop();
                if due - Instant::now() > Duration::from_micros(200) {
                    std::thread::sleep(Duration::from_micros(100));
                }
            }
        }
        publisher.publish(s, notify).map_err(|e| e.to_string())?;
        last_t = s.timestamp_ns;
        sent += 1;
        if let Some(w) = &wheels
            && i < wheel_until
            && k % wheel_every == 0
        {
            let mut reading: WheelState = wheel_reading(wheel_sent, s.timestamp_ns + 1_000_000);
            if wheel_sent == wheel_nan {
                reading.velocity[0] = f64::NAN;
            }
            w.publish(reading, notify).map_err(|e| e.to_string())?;
            wheel_sent += 1;
        }
    }
    // Give the subscriber time to take the last samples before the port goes.
    std::thread::sleep(Duration::from_millis(200));
    Ok((sent, wheels.is_some().then_some(wheel_sent)))
}

fn main() -> ExitCode {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    match run() {
        Ok((n, w)) => {
            println!("published {n}");
            if let Some(w) = w {
                println!("wheel {w}");
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("imu-publisher: {e}");
            ExitCode::FAILURE
        }
    }
}
