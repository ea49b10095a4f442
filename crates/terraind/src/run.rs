//! The top level without a subcommand: command line → validated
//! configuration → the daemon or a replay.

use std::io::Write;

use anyhow::{Context, Result, bail};
use terrain_daemon::config::{Config, ServiceNames};
use terrain_daemon::replay::{PublishTarget, ReplayJob, ReplayOutput, ReplayReport};
use terrain_eval::output_file::Overwrite;

use crate::cli::{RecordChannel, RunArgs};

/// The configuration: defaults, then the file, then the flags; validated.
pub fn config_from_args(a: &RunArgs) -> Result<Config> {
    let mut c = match &a.config {
        Some(path) => Config::load(path)?,
        None => Config::default(),
    };
    macro_rules! set {
        ($($flag:ident => $($field:ident).+),* $(,)?) => {
            $( if let Some(v) = &a.$flag { c.$($field).+ = v.clone().into(); } )*
        };
    }
    if let Some(base) = &a.service_base {
        let allow = c.services.allow_second_instance;
        c.services = ServiceNames::with_base(base);
        c.services.allow_second_instance = allow;
    }
    if let Some(m) = &a.model {
        c.model = Some(m.clone());
    }
    set! {
        log => log,
        imu_service => services.imu,
        imu_event_service => services.imu_event,
        estimate_service => services.estimate,
        estimate_event_service => services.estimate_event,
        status_service => services.status,
        status_event_service => services.status_event,
        wheel_service => services.wheel,
        wheel_event_service => services.wheel_event,
        wheel_buffer => wheel.buffer,
        imu_buffer => limits.imu_buffer,
        imu_max_publishers => limits.imu_max_publishers,
        imu_max_subscribers => limits.imu_max_subscribers,
        estimate_history => limits.estimate_history,
        subscriber_buffer => limits.subscriber_buffer,
        max_subscribers => limits.max_subscribers,
        max_nodes => limits.max_nodes,
        sleep_us => wait.sleep_us,
        fallback_ms => wait.fallback_ms,
        drift_tolerance => ingest.drift_tolerance,
        drift_samples => ingest.drift_samples,
        resync_after => ingest.resync_after,
        filter_reset_after_s => ingest.filter_reset_after_s,
        record_prefix => record.prefix,
        rotate_mb => record.rotate_mb,
        rotate_s => record.rotate_s,
        flush_ms => record.flush_ms,
        chunk_kb => record.chunk_kb,
        queue_capacity => record.queue_capacity,
        status_period_ms => status_period_ms,
    }
    if let Some(w) = a.wait {
        c.wait.strategy = w.into();
    }
    if let Some(w) = a.wheel {
        c.wheel.enabled = w.into();
    }
    if let Some(z) = a.compression {
        c.record.compression = z.into();
    }
    if let Some(dir) = &a.record_dir {
        c.record.dir = Some(dir.clone());
    }
    if a.no_record {
        c.record.dir = None;
    }
    if let Some(list) = &a.record_channels {
        let r = &mut c.record;
        (r.imu, r.wheel, r.features, r.estimates, r.status) = (false, false, false, false, false);
        for item in list {
            match item {
                RecordChannel::Imu => r.imu = true,
                RecordChannel::Wheel => r.wheel = true,
                RecordChannel::Features => r.features = true,
                RecordChannel::Estimates => r.estimates = true,
                RecordChannel::Status => r.status = true,
                RecordChannel::None => {}
            }
        }
    }
    c.validate()?;
    Ok(c)
}

fn init_logging(filter: &str) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(filter));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .try_init();
    // iceoryx2 logs on its own; keep it to real errors (IOX2_LOG_LEVEL wins).
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}

/// Runs the daemon, or the replay with `--replay`.
pub fn run(a: RunArgs) -> Result<()> {
    let cfg = config_from_args(&a)?;
    init_logging(&cfg.log);
    let stop = terrain_daemon::daemon::stop_flag_on_signals()?;
    match &a.replay {
        Some(input) => replay(&a, &cfg, input, &stop),
        None => {
            if cfg.model.is_none() {
                bail!(
                    "no model: pass --model FILE or set `model` in the configuration (see `terraind --help`; train one with `terraind train`)"
                );
            }
            let report = terrain_daemon::daemon::run(&cfg, &stop)?;
            if let Some(r) = &report.recording {
                for f in &r.files {
                    eprintln!("terraind: recorded {}", f.display());
                }
            }
            Ok(())
        }
    }
}

fn replay(
    a: &RunArgs,
    cfg: &Config,
    input: &std::path::Path,
    stop: &std::sync::atomic::AtomicBool,
) -> Result<()> {
    let Some(model) = cfg.model.clone() else {
        bail!("--replay needs a model: pass --model FILE (or set `model` in the configuration)");
    };
    let mut job = ReplayJob::new(input, model);
    job.output = match &a.out {
        Some(p) => ReplayOutput::from_path(p)?,
        None => ReplayOutput::None,
    };
    job.topic = a.topic.clone();
    job.wheel_topic = a.wheel_topic.clone();
    job.rate = a.rate;
    job.ingest = cfg.ingest.clone();
    job.compression = cfg.record.compression;
    job.overwrite = Overwrite::from_force(a.force);
    if a.publish {
        job.publish = Some(PublishTarget {
            names: cfg.services.clone(),
            limits: cfg.limits.clone(),
        });
    }
    let report = terrain_daemon::replay::run(&job, Some(stop))
        .with_context(|| format!("replaying {}", input.display()))?;
    print_report(&report, a.out.is_none())
}

fn print_report(r: &ReplayReport, timeline: bool) -> Result<()> {
    let c = &r.ingest;
    let mut err = std::io::stderr().lock();
    for w in &r.warnings {
        writeln!(err, "terraind: warning: {w}")?;
    }
    let faults = [
        ("non-finite", c.non_finite),
        ("time backwards", c.time_backwards),
        ("time out of range", c.time_out_of_range),
        ("duplicates", c.duplicate),
        ("gaps", c.gap),
        ("rate drift", c.rate_drift),
        ("invalid flags", c.invalid_flags),
        ("undecodable", r.bad_messages),
        ("wheel messages skipped", r.bad_wheel_messages),
        (
            "wheel readings refused",
            r.wheel.invalid + r.wheel.time_faults,
        ),
        ("engine failures", r.engine_errors),
    ];
    let faults: Vec<String> = faults
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(what, n)| format!("{n} {what}"))
        .collect();
    writeln!(
        err,
        "terraind: replayed {} samples, {} windows ({} degraded) in {:.3} s ({:.2} M samples/s); model {:016x}; faults: {}",
        r.samples,
        r.windows,
        r.degraded,
        r.elapsed.as_secs_f64(),
        r.samples_per_second() / 1e6,
        r.model_id,
        if faults.is_empty() {
            "none".to_string()
        } else {
            faults.join(", ")
        }
    )?;
    // Our logs always have the channel; say something when it had messages.
    if r.wheel_readings + r.bad_wheel_messages > 0 {
        let from = match &r.wheel_topic {
            Some(t) => format!("on {t}"),
            None => "from the wheel CSV".to_string(),
        };
        writeln!(
            err,
            "terraind: wheel readings {from}: {} read, {} kept by the engine",
            r.wheel_readings, r.wheel.accepted
        )?;
    }
    if let Some(c) = &r.coherence {
        for line in c.to_string().lines() {
            writeln!(err, "terraind: {line}")?;
        }
    }
    for o in &r.outputs {
        writeln!(err, "terraind: wrote {}", o.display())?;
    }
    drop(err);
    if timeline {
        let mut out = std::io::stdout().lock();
        let input = r
            .inputs
            .first()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        let topic = r
            .topic
            .as_ref()
            .map(|t| format!(" ({t})"))
            .unwrap_or_default();
        writeln!(out, "terrain timeline of {input}{topic}")?;
        write!(out, "{}", r.timeline)?;
        out.flush()?;
    }
    Ok(())
}
