//! Command-line arguments (clap). Only syntax lives here; meaning and validation
//! are in each command's job type.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};
pub use terrain_cli::FeatureOpts;
use terrain_cli::choices::{ClassifierArg, GridArg};
use terrain_daemon::config::{Compression, WaitStrategy, WheelMode};

/// Tells a ground vehicle which terrain it drives on from the vibration its IMU
/// feels.
///
/// Without a subcommand: runs the daemon (IMU samples in over iceoryx2,
/// terrain estimates out), or with --replay FILE replays a recorded drive
/// (CSV, MCAP, rosbag2) through the same engine.
#[derive(Debug, Parser)]
#[command(
    name = "terraind",
    version,
    about,
    long_about = None,
    args_conflicts_with_subcommands = true,
    after_help = "Examples:\n  terraind --config terraind.toml\n  terraind --model model.json --record-dir /var/log/terraind\n  terraind --replay drive.mcap --model model.json --out estimates.csv\n  terraind train --input data/borealtc-mini --out model.json"
)]
pub struct Cli {
    /// What to do (none: the daemon, or --replay).
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Daemon and replay options.
    #[command(flatten)]
    pub run: RunArgs,
}

/// Options of the daemon and of `--replay`. Each daemon option overrides the
/// same setting of the configuration file.
#[derive(Debug, Clone, Default, Args)]
pub struct RunArgs {
    /// Configuration file (TOML); see the committed terraind.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Model file (`terraind train --out`).
    #[arg(long, value_name = "FILE")]
    pub model: Option<PathBuf>,
    /// Log filter (tracing / RUST_LOG syntax, e.g. info, debug, terraind=trace).
    #[arg(long, value_name = "FILTER")]
    pub log: Option<String>,

    /// Replay this drive (CSV, MCAP file, or rosbag2 bag directory) instead of
    /// running the daemon; prints the terrain timeline.
    #[arg(long, value_name = "FILE", help_heading = "Replay")]
    pub replay: Option<PathBuf>,
    /// Write the estimates: OUT.csv (one row per window) or OUT.mcap (IMU,
    /// features and estimates).
    #[arg(long, value_name = "OUT", requires = "replay", help_heading = "Replay")]
    pub out: Option<PathBuf>,
    /// Replace an existing --out file (an output that is an input is refused
    /// always).
    #[arg(long, requires = "out", help_heading = "Replay")]
    pub force: bool,
    /// IMU topic of an MCAP input (default: the one sensor_msgs/msg/Imu topic).
    #[arg(
        long,
        value_name = "TOPIC",
        requires = "replay",
        help_heading = "Replay"
    )]
    pub topic: Option<String>,
    /// Wheel topic of an MCAP input (default: /joint_states, or the one
    /// sensor_msgs/msg/JointState topic; none: IMU only).
    #[arg(
        long,
        value_name = "TOPIC",
        requires = "replay",
        help_heading = "Replay"
    )]
    pub wheel_topic: Option<String>,
    /// Pace: 1.0 replays at the recorded speed (default: as fast as possible).
    #[arg(
        long,
        value_name = "FACTOR",
        requires = "replay",
        help_heading = "Replay"
    )]
    pub rate: Option<f64>,
    /// Also publish the estimates (and status) on iceoryx2.
    #[arg(long, requires = "replay", help_heading = "Replay")]
    pub publish: bool,

    /// IMU service name [services.imu].
    #[arg(long, value_name = "NAME", help_heading = "Services")]
    pub imu_service: Option<String>,
    /// IMU event service name [services.imu_event].
    #[arg(long, value_name = "NAME", help_heading = "Services")]
    pub imu_event_service: Option<String>,
    /// Estimate service name [services.estimate].
    #[arg(long, value_name = "NAME", help_heading = "Services")]
    pub estimate_service: Option<String>,
    /// Estimate event service name [services.estimate_event].
    #[arg(long, value_name = "NAME", help_heading = "Services")]
    pub estimate_event_service: Option<String>,
    /// Status service name [services.status].
    #[arg(long, value_name = "NAME", help_heading = "Services")]
    pub status_service: Option<String>,
    /// Status event service name [services.status_event].
    #[arg(long, value_name = "NAME", help_heading = "Services")]
    pub status_event_service: Option<String>,
    /// Wheel service name [services.wheel].
    #[arg(long, value_name = "NAME", help_heading = "Services")]
    pub wheel_service: Option<String>,
    /// Wheel event service name [services.wheel_event].
    #[arg(long, value_name = "NAME", help_heading = "Services")]
    pub wheel_event_service: Option<String>,
    /// Derive all eight service names from BASE (BASE/imu, BASE/imu/event, …,
    /// BASE/wheel); the single-name flags win.
    #[arg(long, value_name = "BASE", help_heading = "Services")]
    pub service_base: Option<String>,

    /// Buffer of the IMU subscriber, samples [limits.imu_buffer].
    #[arg(long, value_name = "N", help_heading = "Service limits")]
    pub imu_buffer: Option<usize>,
    /// Publishers on the IMU service [limits.imu_max_publishers].
    #[arg(long, value_name = "N", help_heading = "Service limits")]
    pub imu_max_publishers: Option<usize>,
    /// Subscribers on the IMU service [limits.imu_max_subscribers].
    #[arg(long, value_name = "N", help_heading = "Service limits")]
    pub imu_max_subscribers: Option<usize>,
    /// Estimates kept for late joiners [limits.estimate_history].
    #[arg(long, value_name = "N", help_heading = "Service limits")]
    pub estimate_history: Option<usize>,
    /// Largest subscriber buffer of estimates and status [limits.subscriber_buffer].
    #[arg(long, value_name = "N", help_heading = "Service limits")]
    pub subscriber_buffer: Option<usize>,
    /// Subscribers of estimates and status [limits.max_subscribers].
    #[arg(long, value_name = "N", help_heading = "Service limits")]
    pub max_subscribers: Option<usize>,
    /// Nodes per service [limits.max_nodes].
    #[arg(long, value_name = "N", help_heading = "Service limits")]
    pub max_nodes: Option<usize>,

    /// Subscribe to the wheel service: auto (when the model uses wheel
    /// data), on, off [wheel.enabled].
    #[arg(long, value_enum, value_name = "MODE", help_heading = "Wheel service")]
    pub wheel: Option<WheelArg>,
    /// Buffer of the wheel subscriber, readings [wheel.buffer].
    #[arg(long, value_name = "N", help_heading = "Wheel service")]
    pub wheel_buffer: Option<usize>,

    /// Wait strategy [wait.strategy].
    #[arg(long, value_enum, value_name = "STRATEGY", help_heading = "Waiting")]
    pub wait: Option<WaitArg>,
    /// Sleep of the sleep strategy, µs [wait.sleep_us].
    #[arg(long, value_name = "US", help_heading = "Waiting")]
    pub sleep_us: Option<u64>,
    /// Fallback poll tick of the event strategy, ms [wait.fallback_ms].
    #[arg(long, value_name = "MS", help_heading = "Waiting")]
    pub fallback_ms: Option<u64>,

    /// Relative sample-period deviation counted as rate drift [ingest.drift_tolerance].
    #[arg(long, value_name = "FRACTION", help_heading = "Sample checks")]
    pub drift_tolerance: Option<f64>,
    /// Intervals averaged per drift check [ingest.drift_samples].
    #[arg(long, value_name = "N", help_heading = "Sample checks")]
    pub drift_samples: Option<u32>,
    /// Earlier samples in a row taken as a new time base [ingest.resync_after].
    #[arg(long, value_name = "N", help_heading = "Sample checks")]
    pub resync_after: Option<u32>,
    /// A gap longer than this also resets the Bayes filter, s [ingest.filter_reset_after_s].
    #[arg(long, value_name = "S", help_heading = "Sample checks")]
    pub filter_reset_after_s: Option<f64>,

    /// Record to MCAP files in DIR [record.dir].
    #[arg(long, value_name = "DIR", help_heading = "Recording")]
    pub record_dir: Option<PathBuf>,
    /// Do not record, even if the configuration says so.
    #[arg(long, conflicts_with = "record_dir", help_heading = "Recording")]
    pub no_record: bool,
    /// File name prefix [record.prefix].
    #[arg(long, value_name = "PREFIX", help_heading = "Recording")]
    pub record_prefix: Option<String>,
    /// New file after this many MiB, 0 never [record.rotate_mb].
    #[arg(long, value_name = "MIB", help_heading = "Recording")]
    pub rotate_mb: Option<u64>,
    /// New file after this many seconds, 0 never [record.rotate_s].
    #[arg(long, value_name = "S", help_heading = "Recording")]
    pub rotate_s: Option<u64>,
    /// Close the open chunk at least this often, ms [record.flush_ms].
    #[arg(long, value_name = "MS", help_heading = "Recording")]
    pub flush_ms: Option<u64>,
    /// Chunk size, KiB [record.chunk_kb].
    #[arg(long, value_name = "KIB", help_heading = "Recording")]
    pub chunk_kb: Option<u64>,
    /// Compression [record.compression] (also of --replay --out x.mcap).
    #[arg(long, value_enum, value_name = "CODEC", help_heading = "Recording")]
    pub compression: Option<CompressionArg>,
    /// Recorder queue capacity, items [record.queue_capacity].
    #[arg(long, value_name = "N", help_heading = "Recording")]
    pub queue_capacity: Option<usize>,
    /// Channels to record, comma-separated: any of imu, wheel, features,
    /// estimates, status, or none [record.imu, record.wheel, record.features,
    /// record.estimates, record.status].
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        value_name = "LIST",
        help_heading = "Recording"
    )]
    pub record_channels: Option<Vec<RecordChannel>>,

    /// Status period, ms [status_period_ms].
    #[arg(long, value_name = "MS")]
    pub status_period_ms: Option<u64>,
}

/// `--wait`: how the daemon waits for samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WaitArg {
    /// Spin on receive: lowest latency, one core at 100 %.
    #[value(alias = "busy")]
    BusyPoll,
    /// Poll, sleeping --sleep-us when nothing came.
    Sleep,
    /// Block on the IMU event service, with a fallback poll tick.
    Event,
}

impl From<WaitArg> for WaitStrategy {
    fn from(w: WaitArg) -> Self {
        match w {
            WaitArg::BusyPoll => WaitStrategy::BusyPoll,
            WaitArg::Sleep => WaitStrategy::Sleep,
            WaitArg::Event => WaitStrategy::Event,
        }
    }
}

/// `--wheel`: when the daemon subscribes to the wheel service.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WheelArg {
    /// When the model uses wheel data.
    Auto,
    /// Always.
    On,
    /// Never.
    Off,
}

impl From<WheelArg> for WheelMode {
    fn from(w: WheelArg) -> Self {
        match w {
            WheelArg::Auto => WheelMode::Auto,
            WheelArg::On => WheelMode::On,
            WheelArg::Off => WheelMode::Off,
        }
    }
}

/// `--compression`: chunk compression of recordings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CompressionArg {
    /// zstd.
    Zstd,
    /// lz4.
    Lz4,
    /// No compression.
    None,
}

impl From<CompressionArg> for Compression {
    fn from(c: CompressionArg) -> Self {
        match c {
            CompressionArg::Zstd => Compression::Zstd,
            CompressionArg::Lz4 => Compression::Lz4,
            CompressionArg::None => Compression::None,
        }
    }
}

/// An item of `--record-channels`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RecordChannel {
    /// The IMU samples.
    Imu,
    /// The wheel readings (/joint_states).
    Wheel,
    /// The window features.
    Features,
    /// The terrain estimates.
    Estimates,
    /// The 1 Hz status.
    Status,
    /// Nothing (the others off).
    None,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Compute the window features the engine computes, one CSV row per window.
    Features(FeaturesArgs),
    /// Train a terrain model from labelled data (grouped CV grid search, filter
    /// selection, final fit) and write the model file.
    Train(TrainArgs),
    /// MCAP log tools.
    #[command(subcommand)]
    Log(LogCommand),
}

/// `terraind log` subcommands.
#[derive(Debug, Subcommand)]
pub enum LogCommand {
    /// Rewrite the complete chunks of an unfinished recording (a daemon killed
    /// while recording) into a new, finished MCAP file that every reader opens.
    Recover(RecoverArgs),
}

/// Arguments of `terraind log recover`.
#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The unfinished (or any) MCAP file.
    #[arg(value_name = "IN.mcap")]
    pub input: PathBuf,
    /// The new file; refused if it exists, unless --force.
    #[arg(value_name = "OUT.mcap")]
    pub output: PathBuf,
    /// Replace OUT if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `terraind features`.
#[derive(Debug, Args)]
pub struct FeaturesArgs {
    /// Input: an IMU CSV file (or several), or a BorealTC folder (with runs.csv).
    #[arg(long, short, required = true, num_args = 1..)]
    pub input: Vec<PathBuf>,
    /// Feature options.
    #[command(flatten)]
    pub feature: FeatureOpts,
    /// Output CSV file, or `-` for standard output.
    #[arg(long, short)]
    pub out: PathBuf,
    /// Replace an existing --out file (an output that is an input is refused
    /// always).
    #[arg(long)]
    pub force: bool,
}

/// `--filter-selection` of `terraind train`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum FilterSelectionArg {
    /// Out-of-fold posteriors of all runs, natural paths, TPR and segments.
    Natural,
    /// The dissertation's 2/3 : 1/3 split, artificial paths, TPR.
    Split,
}

impl From<FilterSelectionArg> for terrain_filter::training::FilterProtocol {
    fn from(a: FilterSelectionArg) -> Self {
        match a {
            FilterSelectionArg::Natural => terrain_filter::training::FilterProtocol::OutOfFold,
            FilterSelectionArg::Split => terrain_filter::training::FilterProtocol::Split,
        }
    }
}

/// `--single-recording-rule` of `terraind train`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BlindRuleArg {
    /// The classifier's documented defaults.
    Default,
    /// The grid's choice.
    Grid,
}

impl From<BlindRuleArg> for terrain_filter::training::BlindCvRule {
    fn from(a: BlindRuleArg) -> Self {
        match a {
            BlindRuleArg::Default => terrain_filter::training::BlindCvRule::RobustDefault,
            BlindRuleArg::Grid => terrain_filter::training::BlindCvRule::Grid,
        }
    }
}

/// Arguments of `terraind train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Labelled input: a BorealTC folder, or CSV files with a `terrain`/`label` column.
    #[arg(long, short, required = true, num_args = 1..)]
    pub input: Vec<PathBuf>,
    /// Classifier.
    #[arg(long, value_enum, default_value = "svm")]
    pub classifier: ClassifierArg,
    /// Hyper-parameter grid: default (coarse, documented) or full (§5.4.1).
    #[arg(long, value_enum, default_value_t = GridArg::Default)]
    pub grid: GridArg,
    /// Grouped cross-validation folds.
    #[arg(long, default_value_t = 5)]
    pub folds: usize,
    /// Seed of folds, fits and filter selection.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Skip the filter selection and use the static scheme.
    #[arg(long)]
    pub no_filter_selection: bool,
    /// Skip the posterior calibration (temperature scaling fitted on the
    /// grouped out-of-fold posteriors) and use the posteriors as they are.
    #[arg(long)]
    pub no_calibration: bool,
    /// How the filter is chosen: `natural`, on the calibrated out-of-fold
    /// posteriors of all training runs joined end to end, by TPR and
    /// segments (issue #13); or `split`, the dissertation's 2/3 : 1/3 split
    /// by runs on artificial paths, by TPR.
    #[arg(long, value_enum, default_value_t = FilterSelectionArg::Natural)]
    pub filter_selection: FilterSelectionArg,
    /// Run orders (natural paths) of `--filter-selection natural`.
    #[arg(long, default_value_t = terrain_filter::bayes_filter::DEFAULT_NATURAL_RERUNS)]
    pub selection_reruns: usize,
    /// TPR per unit of extra segments (filtered segments / true segments − 1)
    /// in `--filter-selection natural`'s criterion.
    #[arg(long, default_value_t = terrain_filter::bayes_filter::DEFAULT_SEGMENT_WEIGHT)]
    pub segment_weight: f64,
    /// Hyper-parameters when the CV cannot see drive-to-drive shift (one
    /// recording, or a class with fewer than 3 runs): `default`, the
    /// classifier's documented defaults (for the SVM C = 10, gamma = 1/d);
    /// or `grid`, the grid's choice anyway.
    #[arg(long, value_enum, default_value_t = BlindRuleArg::Default)]
    pub single_recording_rule: BlindRuleArg,
    /// Feature options.
    #[command(flatten)]
    pub feature: FeatureOpts,
    /// Output model file (JSON).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Replace an existing --out file (an output that is an input is refused
    /// always).
    #[arg(long)]
    pub force: bool,
    /// Leave these runs out of training, comma-separated run ids (BorealTC
    /// `TERRAIN/XX`, or a CSV file's stem), e.g. the runs a demo drive or a
    /// held-out test is made of. Each must name a run of the input.
    #[arg(long, value_delimiter = ',', value_name = "RUN_ID")]
    pub exclude_runs: Vec<String>,
}
