//! The JSON records of the derived-data channels, with their JSON schemas.
//!
//! Numbers must be finite: JSON has no NaN, so writing a non-finite value is
//! an error rather than a silent `null`.

use serde::de::{DeserializeOwned, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::schema::{CLUSTER_TOPIC, ESTIMATE_TOPIC, FEATURES_TOPIC, LABEL_TOPIC, STATUS_TOPIC};

/// A record type of a JSON channel: its topic, schema name and schema.
pub trait JsonRecord: Serialize + DeserializeOwned {
    /// Default topic.
    const TOPIC: &'static str;
    /// Schema name (versioned, like the shared-memory type names).
    const SCHEMA_NAME: &'static str;
    /// JSON Schema (draft 2020-12) of one message.
    const SCHEMA: &'static str;
    /// Checks what serde cannot: finite numbers, consistent fields. `Err` names the field.
    fn check(&self) -> Result<(), String>;
}

/// Name → value pairs kept in their given order, written as a JSON object
/// (`{"asphalt": 0.9, "grass": 0.1}`); reading keeps the file's order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NamedValues(pub Vec<(String, f64)>);

impl NamedValues {
    /// Pairs `names` with `values` (the shorter one decides the length).
    pub fn from_pairs<S: AsRef<str>>(names: &[S], values: &[f64]) -> Self {
        Self(
            names
                .iter()
                .zip(values)
                .map(|(n, v)| (n.as_ref().to_string(), *v))
                .collect(),
        )
    }

    /// The value of `name`, if present.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| *v)
    }

    /// The values in order.
    pub fn values(&self) -> impl Iterator<Item = f64> + '_ {
        self.0.iter().map(|(_, v)| *v)
    }

    /// The names in order.
    pub fn names(&self) -> impl Iterator<Item = &str> + '_ {
        self.0.iter().map(|(n, _)| n.as_str())
    }

    fn check(&self, field: &str) -> Result<(), String> {
        for (name, v) in &self.0 {
            if !v.is_finite() {
                return Err(format!("{field}.{name} is {v}, not a finite number"));
            }
        }
        Ok(())
    }
}

impl Serialize for NamedValues {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for NamedValues {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = NamedValues;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("an object of name → number")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<NamedValues, A::Error> {
                let mut out = Vec::with_capacity(map.size_hint().unwrap_or(0));
                while let Some((k, v)) = map.next_entry::<String, f64>()? {
                    out.push((k, v));
                }
                Ok(NamedValues(out))
            }
        }
        deserializer.deserialize_map(V)
    }
}

fn finite(field: &str, v: f64) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!("{field} is {v}, not a finite number"))
    }
}

fn ordered(start: u64, end: u64) -> Result<(), String> {
    if start <= end {
        Ok(())
    } else {
        Err(format!(
            "window_start_ns {start} is after window_end_ns {end}"
        ))
    }
}

/// One terrain estimate (`/terrain/estimate`), classes by name.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimateRecord {
    /// Timestamp of the window's first sample, ns.
    pub window_start_ns: u64,
    /// Timestamp of the window's last sample, ns.
    pub window_end_ns: u64,
    /// Class of this window alone.
    pub class: String,
    /// Class after the temporal filter.
    pub filtered_class: String,
    /// Filtered posterior of `filtered_class`.
    pub confidence: f64,
    /// Per-window posterior, class name → probability.
    pub posterior: NamedValues,
    /// Filtered posterior, class name → probability.
    pub filtered: NamedValues,
    /// Samples in the window.
    pub window_size: u32,
    /// The MSPRT switched class at this window.
    pub msprt_switched: bool,
    /// The input was degraded (gap, bad samples).
    pub degraded: bool,
}

impl JsonRecord for EstimateRecord {
    const TOPIC: &'static str = ESTIMATE_TOPIC;
    const SCHEMA_NAME: &'static str = "terrain.Estimate.v1";
    const SCHEMA: &'static str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "terrain.Estimate.v1",
  "description": "Terrain estimate of one window; times in ns, classes by name",
  "type": "object",
  "properties": {
    "window_start_ns": {"type": "integer", "minimum": 0, "description": "first sample of the window, ns"},
    "window_end_ns": {"type": "integer", "minimum": 0, "description": "last sample of the window, ns"},
    "class": {"type": "string", "description": "class of this window alone"},
    "filtered_class": {"type": "string", "description": "class after the temporal filter"},
    "confidence": {"type": "number", "minimum": 0, "maximum": 1, "description": "filtered posterior of filtered_class"},
    "posterior": {"type": "object", "additionalProperties": {"type": "number"}, "description": "class name -> per-window posterior"},
    "filtered": {"type": "object", "additionalProperties": {"type": "number"}, "description": "class name -> filtered posterior"},
    "window_size": {"type": "integer", "minimum": 0, "description": "samples in the window"},
    "msprt_switched": {"type": "boolean", "description": "the MSPRT switched class at this window"},
    "degraded": {"type": "boolean", "description": "degraded input (gap, bad samples)"}
  },
  "required": ["window_start_ns", "window_end_ns", "class", "filtered_class", "confidence", "posterior", "filtered", "window_size", "msprt_switched", "degraded"]
}"#;

    fn check(&self) -> Result<(), String> {
        ordered(self.window_start_ns, self.window_end_ns)?;
        finite("confidence", self.confidence)?;
        self.posterior.check("posterior")?;
        self.filtered.check("filtered")
    }
}

/// The features of one window (`/terrain/features`), column name → value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeaturesRecord {
    /// Timestamp of the window's first sample, ns.
    pub window_start_ns: u64,
    /// Timestamp of the window's last sample, ns.
    pub window_end_ns: u64,
    /// Feature column (e.g. `az.lb0`) → value.
    pub features: NamedValues,
}

impl JsonRecord for FeaturesRecord {
    const TOPIC: &'static str = FEATURES_TOPIC;
    const SCHEMA_NAME: &'static str = "terrain.Features.v1";
    const SCHEMA: &'static str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "terrain.Features.v1",
  "description": "Feature vector of one window; times in ns",
  "type": "object",
  "properties": {
    "window_start_ns": {"type": "integer", "minimum": 0},
    "window_end_ns": {"type": "integer", "minimum": 0},
    "features": {"type": "object", "additionalProperties": {"type": "number"}, "description": "column name -> value, in column order"}
  },
  "required": ["window_start_ns", "window_end_ns", "features"]
}"#;

    fn check(&self) -> Result<(), String> {
        ordered(self.window_start_ns, self.window_end_ns)?;
        self.features.check("features")
    }
}

/// A terrain label (`/terrain/label`): `label` holds from `start_ns` until
/// `end_ns`, or until the next label (or the end of the log) when `end_ns` is absent.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct LabelRecord {
    /// Start of the labelled span, ns (same clock as the IMU timestamps).
    pub start_ns: u64,
    /// End of the span, ns, exclusive; `None`: until the next label.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub end_ns: Option<u64>,
    /// Terrain class name.
    pub label: String,
}

impl JsonRecord for LabelRecord {
    const TOPIC: &'static str = LABEL_TOPIC;
    const SCHEMA_NAME: &'static str = "terrain.Label.v1";
    const SCHEMA: &'static str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "terrain.Label.v1",
  "description": "Terrain label from start_ns until end_ns (exclusive) or, without end_ns, until the next label",
  "type": "object",
  "properties": {
    "start_ns": {"type": "integer", "minimum": 0},
    "end_ns": {"type": "integer", "minimum": 0},
    "label": {"type": "string", "minLength": 1}
  },
  "required": ["start_ns", "label"]
}"#;

    fn check(&self) -> Result<(), String> {
        if self.label.is_empty() {
            return Err("label is empty".to_string());
        }
        match self.end_ns {
            Some(end) if end < self.start_ns => {
                Err(format!("end_ns {end} is before start_ns {}", self.start_ns))
            }
            _ => Ok(()),
        }
    }
}

/// A cluster assignment of one window (`/terrain/cluster`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClusterRecord {
    /// Timestamp of the window's first sample, ns.
    pub window_start_ns: u64,
    /// Timestamp of the window's last sample, ns.
    pub window_end_ns: u64,
    /// Cluster index, `0..k`.
    pub cluster: u32,
    /// Cluster posterior (length k), if the method gives one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub posterior: Option<Vec<f64>>,
}

impl JsonRecord for ClusterRecord {
    const TOPIC: &'static str = CLUSTER_TOPIC;
    const SCHEMA_NAME: &'static str = "terrain.Cluster.v1";
    const SCHEMA: &'static str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "terrain.Cluster.v1",
  "description": "Cluster of one window; times in ns",
  "type": "object",
  "properties": {
    "window_start_ns": {"type": "integer", "minimum": 0},
    "window_end_ns": {"type": "integer", "minimum": 0},
    "cluster": {"type": "integer", "minimum": 0},
    "posterior": {"type": "array", "items": {"type": "number"}, "description": "cluster posterior, index = cluster"}
  },
  "required": ["window_start_ns", "window_end_ns", "cluster"]
}"#;

    fn check(&self) -> Result<(), String> {
        ordered(self.window_start_ns, self.window_end_ns)?;
        for (i, v) in self.posterior.iter().flatten().enumerate() {
            finite(&format!("posterior[{i}]"), *v)?;
        }
        Ok(())
    }
}

macro_rules! status_record {
    ($( $(#[$doc:meta])* $field:ident ),* $(,)?) => {
        /// Daemon status (`/terrain/status`): the fields of `terrain_msgs::Status`
        /// (same names and meaning; counters since start, percentiles over the
        /// windows since the previous status, times in ns).
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
        pub struct StatusRecord {
            $( $(#[$doc])* pub $field: u64, )*
            /// Bit 0 recording, bit 1 input degraded now.
            pub flags: u32,
            /// The wheel service's counters, when the daemon subscribes to it
            /// (not in the shared-memory `Status.v1`, whose layout is frozen;
            /// absent in older logs).
            #[serde(default, skip_serializing_if = "Option::is_none")]
            pub wheel: Option<WheelStatus>,
        }

        impl StatusRecord {
            /// Field names in order (the u64 counters, then `flags`).
            pub const FIELD_NAMES: &'static [&'static str] = &[$(stringify!($field),)* "flags"];
        }
    };
}

status_record! {
    /// Wall-clock time this status was produced, ns since the UNIX epoch.
    timestamp_ns,
    /// +1 per status.
    seq,
    /// Since daemon start, ns.
    uptime_ns,
    /// Loaded model (0: none).
    model_id,
    /// Samples received.
    samples_in,
    /// Samples accepted into the framer.
    samples_accepted,
    /// Windows completed.
    windows,
    /// Estimates published.
    estimates_out,
    /// Estimates published with the degraded flag.
    estimates_degraded,
    /// NaN/Inf samples.
    fault_non_finite,
    /// Timestamps going backwards.
    fault_time_backwards,
    /// Duplicate timestamps.
    fault_duplicate,
    /// Gaps longer than one sample period.
    fault_gap,
    /// Sample-rate drift.
    fault_rate_drift,
    /// Samples without both valid flags.
    fault_invalid_flags,
    /// Samples missing by sequence number.
    fault_seq_lost,
    /// Publish failures.
    fault_publish,
    /// Items dropped, recorder queue full.
    fault_recorder_queue_full,
    /// Recorder write failures.
    fault_recorder_write,
    /// Framer resets.
    framer_resets,
    /// Most samples taken in one wake-up.
    ingest_batch_hwm,
    /// Highest recorder queue occupancy.
    recorder_queue_hwm,
    /// Recorder queue capacity.
    recorder_queue_capacity,
    /// Per-window processing time, median, ns.
    window_time_p50_ns,
    /// Per-window processing time, p99, ns.
    window_time_p99_ns,
    /// Per-window processing time, max, ns.
    window_time_max_ns,
    /// Latency, median, ns.
    latency_p50_ns,
    /// Latency, p99, ns.
    latency_p99_ns,
    /// Latency, max, ns.
    latency_max_ns,
    /// Windows behind the percentiles.
    interval_windows,
}

/// The wheel part of a [`StatusRecord`]: counters since daemon start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct WheelStatus {
    /// Readings received on the wheel service.
    pub readings_in: u64,
    /// Readings the engine kept.
    pub accepted: u64,
    /// Readings refused for their wheel count, flags or a non-finite value.
    pub invalid: u64,
    /// Readings refused because their time did not increase.
    pub time_faults: u64,
    /// Readings missing according to `WheelState::seq` jumps.
    pub seq_lost: u64,
    /// Receive failures on the wheel subscriber.
    pub receive_faults: u64,
}

impl JsonRecord for StatusRecord {
    const TOPIC: &'static str = STATUS_TOPIC;
    const SCHEMA_NAME: &'static str = "terrain.Status.v1";
    const SCHEMA: &'static str = STATUS_SCHEMA;

    fn check(&self) -> Result<(), String> {
        Ok(())
    }
}

/// Every status field is a non-negative integer and required.
const STATUS_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "terrain.Status.v1",
  "description": "Daemon status: counters since start, percentiles (ns) over the windows since the previous status; fields as terrain_msgs::Status",
  "type": "object",
  "properties": {
    "timestamp_ns": {"type": "integer", "minimum": 0},
    "seq": {"type": "integer", "minimum": 0},
    "uptime_ns": {"type": "integer", "minimum": 0},
    "model_id": {"type": "integer", "minimum": 0},
    "samples_in": {"type": "integer", "minimum": 0},
    "samples_accepted": {"type": "integer", "minimum": 0},
    "windows": {"type": "integer", "minimum": 0},
    "estimates_out": {"type": "integer", "minimum": 0},
    "estimates_degraded": {"type": "integer", "minimum": 0},
    "fault_non_finite": {"type": "integer", "minimum": 0},
    "fault_time_backwards": {"type": "integer", "minimum": 0},
    "fault_duplicate": {"type": "integer", "minimum": 0},
    "fault_gap": {"type": "integer", "minimum": 0},
    "fault_rate_drift": {"type": "integer", "minimum": 0},
    "fault_invalid_flags": {"type": "integer", "minimum": 0},
    "fault_seq_lost": {"type": "integer", "minimum": 0},
    "fault_publish": {"type": "integer", "minimum": 0},
    "fault_recorder_queue_full": {"type": "integer", "minimum": 0},
    "fault_recorder_write": {"type": "integer", "minimum": 0},
    "framer_resets": {"type": "integer", "minimum": 0},
    "ingest_batch_hwm": {"type": "integer", "minimum": 0},
    "recorder_queue_hwm": {"type": "integer", "minimum": 0},
    "recorder_queue_capacity": {"type": "integer", "minimum": 0},
    "window_time_p50_ns": {"type": "integer", "minimum": 0},
    "window_time_p99_ns": {"type": "integer", "minimum": 0},
    "window_time_max_ns": {"type": "integer", "minimum": 0},
    "latency_p50_ns": {"type": "integer", "minimum": 0},
    "latency_p99_ns": {"type": "integer", "minimum": 0},
    "latency_max_ns": {"type": "integer", "minimum": 0},
    "interval_windows": {"type": "integer", "minimum": 0},
    "flags": {"type": "integer", "minimum": 0, "description": "bit 0 recording, bit 1 input degraded now"},
    "wheel": {
      "type": "object",
      "description": "wheel-service counters since start, present when the daemon subscribes to the wheel service",
      "properties": {
        "readings_in": {"type": "integer", "minimum": 0},
        "accepted": {"type": "integer", "minimum": 0},
        "invalid": {"type": "integer", "minimum": 0, "description": "refused: wheel count, flags or a non-finite value"},
        "time_faults": {"type": "integer", "minimum": 0, "description": "refused: time did not increase"},
        "seq_lost": {"type": "integer", "minimum": 0, "description": "missing by seq jumps"},
        "receive_faults": {"type": "integer", "minimum": 0}
      },
      "required": ["readings_in", "accepted", "invalid", "time_faults", "seq_lost", "receive_faults"]
    }
  },
  "required": ["timestamp_ns", "seq", "uptime_ns", "model_id", "samples_in", "samples_accepted", "windows", "estimates_out", "estimates_degraded", "fault_non_finite", "fault_time_backwards", "fault_duplicate", "fault_gap", "fault_rate_drift", "fault_invalid_flags", "fault_seq_lost", "fault_publish", "fault_recorder_queue_full", "fault_recorder_write", "framer_resets", "ingest_batch_hwm", "recorder_queue_hwm", "recorder_queue_capacity", "window_time_p50_ns", "window_time_p99_ns", "window_time_max_ns", "latency_p50_ns", "latency_p99_ns", "latency_max_ns", "interval_windows", "flags"]
}"#;
