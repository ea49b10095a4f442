/*
 * terrain_msgs.h: the shared-memory payloads of the terrain daemon for C and
 * C++ clients of iceoryx2 (mirror of the Rust crate terrain-msgs, v1).
 *
 * The layout is frozen and checked against the Rust types by the crate's tests
 * (sizes, alignment, every field offset and type). Adding a field means a new
 * type name (.v2), never a silent change.
 *
 * Units: timestamps uint64 ns, accelerations m/s^2 (specific force, gravity
 * included, body frame, z up), angular rates rad/s, wheel velocities m/s,
 * wheel efforts A (motor current) or N m (torque).
 *
 * With the iceoryx2 C or C++ binding, set the payload type name to the
 * TERRAIN_*_TYPE_NAME string, size sizeof(...) and alignment 8, and the user
 * header to "()" (size 0, alignment 1).
 */
#ifndef TERRAIN_MSGS_H
#define TERRAIN_MSGS_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Services (publish-subscribe) and their companion event services. */
#define TERRAIN_IMU_SERVICE "terrain/imu"
#define TERRAIN_IMU_EVENT_SERVICE "terrain/imu/event"
#define TERRAIN_ESTIMATE_SERVICE "terrain/estimate"
#define TERRAIN_ESTIMATE_EVENT_SERVICE "terrain/estimate/event"
#define TERRAIN_STATUS_SERVICE "terrain/status"
#define TERRAIN_STATUS_EVENT_SERVICE "terrain/status/event"
#define TERRAIN_WHEEL_SERVICE "terrain/wheel"
#define TERRAIN_WHEEL_EVENT_SERVICE "terrain/wheel/event"
/* Event id sent after each publish; listeners treat any id as "new data". */
#define TERRAIN_NEW_DATA_EVENT_ID 1
/* Service attributes of the estimate service. */
#define TERRAIN_ATTRIBUTE_MODEL_ID "terrain.model_id"
#define TERRAIN_ATTRIBUTE_CLASS_NAMES "terrain.class_names"

#define TERRAIN_MAX_CLASSES 16
#define TERRAIN_MAX_WHEELS 4

/* ImuSample: one IMU reading, published on terrain/imu. */
#define TERRAIN_IMU_SAMPLE_TYPE_NAME "terrain.ImuSample.v1"
#define TERRAIN_IMU_SAMPLE_ACCEL_VALID 1u /* flags bit 0 */
#define TERRAIN_IMU_SAMPLE_GYRO_VALID 2u  /* flags bit 1 */

typedef struct TerrainImuSample {
    uint64_t timestamp_ns; /* time the sample was taken, ns (must increase) */
    uint64_t seq;          /* +1 per sample; a jump means samples were lost */
    double accel[3];       /* specific force x, y, z, m/s^2 */
    double gyro[3];        /* angular rate x, y, z, rad/s */
    uint32_t flags;        /* bit 0 accel valid, bit 1 gyro valid */
    uint32_t reserved;     /* always 0 */
} TerrainImuSample;

/* TerrainEstimate: the estimate for one window, published on terrain/estimate. */
#define TERRAIN_ESTIMATE_TYPE_NAME "terrain.TerrainEstimate.v1"
#define TERRAIN_ESTIMATE_MSPRT_SWITCHED 1u /* flags bit 0 */
#define TERRAIN_ESTIMATE_DEGRADED 2u       /* flags bit 1 */

typedef struct TerrainEstimate {
    uint64_t window_start_ns; /* first sample of the window, ns */
    uint64_t window_end_ns;   /* last sample of the window, ns */
    uint64_t seq;             /* +1 per estimate */
    uint64_t model_id;        /* model that produced it */
    uint64_t latency_ns;      /* last sample received -> estimate published */
    uint32_t n_classes;       /* entries used in posterior and filtered */
    uint32_t class_;          /* per-window class; "class" in Rust and Python
                                 (renamed here: class is a C++ keyword) */
    uint32_t filtered_class;  /* class after the temporal filter */
    uint32_t window_size;     /* samples in the window */
    uint32_t flags;           /* bit 0 MSPRT switched, bit 1 degraded input */
    uint32_t reserved;        /* always 0 */
    double confidence;        /* filtered posterior of filtered_class */
    double posterior[TERRAIN_MAX_CLASSES]; /* per-window posterior */
    double filtered[TERRAIN_MAX_CLASSES];  /* filtered posterior */
} TerrainEstimate;

/*
 * Status: daemon health, published on terrain/status at 1 Hz. Counters count
 * from daemon start; the _p50_ns, _p99_ns and _max_ns fields cover the interval_windows
 * windows since the previous Status; high-water marks are since start.
 */
#define TERRAIN_STATUS_TYPE_NAME "terrain.Status.v1"
#define TERRAIN_STATUS_RECORDING 1u /* flags bit 0 */
#define TERRAIN_STATUS_DEGRADED 2u  /* flags bit 1 */

typedef struct TerrainStatus {
    uint64_t timestamp_ns; /* wall clock when produced, ns since the UNIX epoch */
    uint64_t seq; /* +1 per status */
    uint64_t uptime_ns; /* since daemon start, ns */
    uint64_t model_id; /* loaded model (0: none) */
    uint64_t samples_in; /* received on the IMU service */
    uint64_t samples_accepted; /* passed every check, into the framer */
    uint64_t windows; /* windows completed */
    uint64_t estimates_out; /* estimates published */
    uint64_t estimates_degraded; /* published with the degraded flag */
    uint64_t fault_non_finite; /* NaN/Inf samples (rejected) */
    uint64_t fault_time_backwards; /* timestamp went backwards (rejected) */
    uint64_t fault_duplicate; /* same timestamp as previous (rejected) */
    uint64_t fault_gap; /* gaps > one sample period (framer reset) */
    uint64_t fault_rate_drift; /* sample-rate drift beyond tolerance */
    uint64_t fault_invalid_flags; /* accel or gyro not valid (rejected) */
    uint64_t fault_seq_lost; /* samples missing by seq jumps */
    uint64_t fault_publish; /* publish failures */
    uint64_t fault_recorder_queue_full; /* items dropped, recorder queue full */
    uint64_t fault_recorder_write; /* recorder I/O failures */
    uint64_t framer_resets; /* framer resets */
    uint64_t ingest_batch_hwm; /* most samples taken in one wake-up */
    uint64_t recorder_queue_hwm; /* highest recorder queue occupancy */
    uint64_t recorder_queue_capacity; /* recorder queue capacity */
    uint64_t window_time_p50_ns; /* per-window processing time, median */
    uint64_t window_time_p99_ns; /* per-window processing time, p99 */
    uint64_t window_time_max_ns; /* per-window processing time, max */
    uint64_t latency_p50_ns; /* last sample -> estimate published, median */
    uint64_t latency_p99_ns; /* latency, p99 */
    uint64_t latency_max_ns; /* latency, max */
    uint64_t interval_windows; /* windows behind the percentiles */
    uint32_t flags;    /* bit 0 recording, bit 1 input degraded now */
    uint32_t reserved; /* always 0 */
} TerrainStatus;

/*
 * WheelState: one wheel-service reading, published on terrain/wheel at the
 * wheel process's own rate. Entries left first: n_wheels 2 is [left, right]
 * (the two sides of a skid-steer robot), 4 is [front_left, front_right,
 * rear_left, rear_right] (even index left, odd index right); unused entries 0.
 */
#define TERRAIN_WHEEL_STATE_TYPE_NAME "terrain.WheelState.v1"
#define TERRAIN_WHEEL_STATE_VELOCITY_VALID 1u /* flags bit 0 */
#define TERRAIN_WHEEL_STATE_EFFORT_VALID 2u   /* flags bit 1 */

typedef struct TerrainWheelState {
    uint64_t timestamp_ns;                /* time of the reading, ns, IMU clock */
    uint64_t seq;                         /* +1 per reading; a jump means loss */
    double velocity[TERRAIN_MAX_WHEELS];  /* m/s per side or wheel, left first */
    double effort[TERRAIN_MAX_WHEELS];    /* motor current A (or torque), same order */
    uint32_t n_wheels;                    /* entries used, 1..4 (2: skid-steer sides) */
    uint32_t flags;                       /* bit 0 velocity valid, bit 1 effort valid */
} TerrainWheelState;

#if defined(__cplusplus)
static_assert(sizeof(TerrainImuSample) == 72, "TerrainImuSample layout");
static_assert(sizeof(TerrainEstimate) == 328, "TerrainEstimate layout");
static_assert(sizeof(TerrainStatus) == 248, "TerrainStatus layout");
static_assert(sizeof(TerrainWheelState) == 88, "TerrainWheelState layout");
#elif defined(__STDC_VERSION__) && __STDC_VERSION__ >= 201112L
_Static_assert(sizeof(TerrainImuSample) == 72, "TerrainImuSample layout");
_Static_assert(sizeof(TerrainEstimate) == 328, "TerrainEstimate layout");
_Static_assert(sizeof(TerrainStatus) == 248, "TerrainStatus layout");
_Static_assert(sizeof(TerrainWheelState) == 88, "TerrainWheelState layout");
#endif

#ifdef __cplusplus
}
#endif

#endif /* TERRAIN_MSGS_H */
