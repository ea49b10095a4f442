"""ctypes mirror of the terrain daemon's shared-memory payloads (terrain-msgs v1).

Use these classes with the ``iceoryx2`` Python package::

    import iceoryx2 as iox2
    import terrain_msgs as tm

    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    service = (
        node.service_builder(iox2.ServiceName.new(tm.ESTIMATE_SERVICE))
        .publish_subscribe(tm.TerrainEstimate)
        .open()
    )
    subscriber = service.subscriber_builder().create()
    sample = subscriber.receive()
    if sample is not None:
        estimate = tm.TerrainEstimate.from_buffer_copy(sample.payload().contents)

iceoryx2 matches a service by type name, size and alignment; ``type_name()``
returns the versioned names of the Rust types, and the layout (sizes, every
field offset and type) is checked against the Rust crate by its tests. Copy a
payload out of shared memory (``from_buffer_copy``) before releasing the sample.

Units: timestamps ns, accelerations m/s^2 (specific force, gravity included,
body frame, z up), angular rates rad/s, wheel velocities m/s, wheel efforts A
(motor current) or N m (torque).
"""

import ctypes

IMU_SERVICE = "terrain/imu"
IMU_EVENT_SERVICE = "terrain/imu/event"
ESTIMATE_SERVICE = "terrain/estimate"
ESTIMATE_EVENT_SERVICE = "terrain/estimate/event"
STATUS_SERVICE = "terrain/status"
STATUS_EVENT_SERVICE = "terrain/status/event"
WHEEL_SERVICE = "terrain/wheel"
WHEEL_EVENT_SERVICE = "terrain/wheel/event"
#: Event id sent after each publish; listeners treat any id as "new data".
NEW_DATA_EVENT_ID = 1
#: Estimate-service attribute: model id, 16 lower-case hex digits.
ATTRIBUTE_MODEL_ID = "terrain.model_id"
#: Estimate-service attribute: class names in class-index order, comma-separated.
ATTRIBUTE_CLASS_NAMES = "terrain.class_names"

MAX_CLASSES = 16
#: Most wheels (or sides) a WheelState carries.
MAX_WHEELS = 4


class _Payload(ctypes.Structure):
    """A shared-memory payload: a ctypes layout with the versioned type name
    ``TYPE_NAME`` of its Rust type, which iceoryx2 matches services by."""

    TYPE_NAME = ""

    @classmethod
    def type_name(cls) -> str:
        """The iceoryx2 type name, identical to the Rust type's."""
        return cls.TYPE_NAME


class ImuSample(_Payload):
    """One IMU reading, published on ``terrain/imu`` (72 bytes)."""

    TYPE_NAME = "terrain.ImuSample.v1"

    _fields_ = [
        ("timestamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("accel", ctypes.c_double * 3),
        ("gyro", ctypes.c_double * 3),
        ("flags", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]

    ACCEL_VALID = 1 << 0
    GYRO_VALID = 1 << 1


    @classmethod
    def new(cls, timestamp_ns, seq, accel, gyro):
        """A sample with both accel and gyro marked valid."""
        return cls(
            timestamp_ns=timestamp_ns,
            seq=seq,
            accel=(ctypes.c_double * 3)(*accel),
            gyro=(ctypes.c_double * 3)(*gyro),
            flags=cls.ACCEL_VALID | cls.GYRO_VALID,
            reserved=0,
        )

    def __repr__(self) -> str:
        return (
            f"ImuSample(timestamp_ns={self.timestamp_ns}, seq={self.seq}, "
            f"accel={list(self.accel)}, gyro={list(self.gyro)}, flags={self.flags})"
        )


class TerrainEstimate(_Payload):
    """The estimate for one window, published on ``terrain/estimate`` (328 bytes)."""

    TYPE_NAME = "terrain.TerrainEstimate.v1"

    _fields_ = [
        ("window_start_ns", ctypes.c_uint64),
        ("window_end_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("model_id", ctypes.c_uint64),
        ("latency_ns", ctypes.c_uint64),
        ("n_classes", ctypes.c_uint32),
        ("class", ctypes.c_uint32),
        ("filtered_class", ctypes.c_uint32),
        ("window_size", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
        ("confidence", ctypes.c_double),
        ("posterior", ctypes.c_double * MAX_CLASSES),
        ("filtered", ctypes.c_double * MAX_CLASSES),
    ]

    MSPRT_SWITCHED = 1 << 0
    DEGRADED = 1 << 1


    def used_classes(self) -> int:
        """``n_classes`` capped at ``MAX_CLASSES``."""
        return min(self.n_classes, MAX_CLASSES)

    def posterior_list(self):
        """The used part of ``posterior``."""
        return list(self.posterior[: self.used_classes()])

    def filtered_list(self):
        """The used part of ``filtered``."""
        return list(self.filtered[: self.used_classes()])

    def __repr__(self) -> str:
        return (
            f"TerrainEstimate(window_end_ns={self.window_end_ns}, seq={self.seq}, "
            f"class={getattr(self, 'class')}, filtered_class={self.filtered_class}, "
            f"confidence={self.confidence:.3f}, flags={self.flags})"
        )


class Status(_Payload):
    """Daemon health, published on ``terrain/status`` at 1 Hz (248 bytes).

    Counters count from daemon start; ``*_p50_ns``/``*_p99_ns``/``*_max_ns``
    cover the ``interval_windows`` windows since the previous status.
    """

    TYPE_NAME = "terrain.Status.v1"

    _fields_ = [
        ("timestamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("uptime_ns", ctypes.c_uint64),
        ("model_id", ctypes.c_uint64),
        ("samples_in", ctypes.c_uint64),
        ("samples_accepted", ctypes.c_uint64),
        ("windows", ctypes.c_uint64),
        ("estimates_out", ctypes.c_uint64),
        ("estimates_degraded", ctypes.c_uint64),
        ("fault_non_finite", ctypes.c_uint64),
        ("fault_time_backwards", ctypes.c_uint64),
        ("fault_duplicate", ctypes.c_uint64),
        ("fault_gap", ctypes.c_uint64),
        ("fault_rate_drift", ctypes.c_uint64),
        ("fault_invalid_flags", ctypes.c_uint64),
        ("fault_seq_lost", ctypes.c_uint64),
        ("fault_publish", ctypes.c_uint64),
        ("fault_recorder_queue_full", ctypes.c_uint64),
        ("fault_recorder_write", ctypes.c_uint64),
        ("framer_resets", ctypes.c_uint64),
        ("ingest_batch_hwm", ctypes.c_uint64),
        ("recorder_queue_hwm", ctypes.c_uint64),
        ("recorder_queue_capacity", ctypes.c_uint64),
        ("window_time_p50_ns", ctypes.c_uint64),
        ("window_time_p99_ns", ctypes.c_uint64),
        ("window_time_max_ns", ctypes.c_uint64),
        ("latency_p50_ns", ctypes.c_uint64),
        ("latency_p99_ns", ctypes.c_uint64),
        ("latency_max_ns", ctypes.c_uint64),
        ("interval_windows", ctypes.c_uint64),
        ("flags", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]

    RECORDING = 1 << 0
    DEGRADED = 1 << 1


    def to_dict(self):
        """All fields as a plain dict."""
        return {name: getattr(self, name) for name, _ in self._fields_}


class WheelState(_Payload):
    """One wheel-service reading, published on ``terrain/wheel`` (88 bytes).

    Entries left first: ``n_wheels`` 2 is [left, right] (the two sides of a
    skid-steer robot), 4 is [front_left, front_right, rear_left, rear_right]
    (even index left, odd index right); unused entries 0.
    """

    TYPE_NAME = "terrain.WheelState.v1"

    _fields_ = [
        ("timestamp_ns", ctypes.c_uint64),
        ("seq", ctypes.c_uint64),
        ("velocity", ctypes.c_double * MAX_WHEELS),
        ("effort", ctypes.c_double * MAX_WHEELS),
        ("n_wheels", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
    ]

    VELOCITY_VALID = 1 << 0
    EFFORT_VALID = 1 << 1


    @classmethod
    def new(cls, timestamp_ns, seq, velocity, effort):
        """A reading of len(velocity) wheels with velocity and effort marked valid."""
        n = len(velocity)
        if not 1 <= n <= MAX_WHEELS or len(effort) != n:
            raise ValueError(f"{n} velocities and {len(effort)} efforts: need 1..{MAX_WHEELS} of each, as many")
        pad = [0.0] * (MAX_WHEELS - n)
        return cls(
            timestamp_ns=timestamp_ns,
            seq=seq,
            velocity=(ctypes.c_double * MAX_WHEELS)(*velocity, *pad),
            effort=(ctypes.c_double * MAX_WHEELS)(*effort, *pad),
            n_wheels=n,
            flags=cls.VELOCITY_VALID | cls.EFFORT_VALID,
        )

    def __repr__(self) -> str:
        n = min(self.n_wheels, MAX_WHEELS)
        return (
            f"WheelState(timestamp_ns={self.timestamp_ns}, seq={self.seq}, "
            f"velocity={list(self.velocity[:n])}, effort={list(self.effort[:n])}, flags={self.flags})"
        )


# Fail at import rather than corrupt shared memory if ctypes ever disagrees.
assert ctypes.sizeof(ImuSample) == 72 and ctypes.alignment(ImuSample) == 8
assert ctypes.sizeof(TerrainEstimate) == 328 and ctypes.alignment(TerrainEstimate) == 8
assert ctypes.sizeof(Status) == 248 and ctypes.alignment(Status) == 8
assert ctypes.sizeof(WheelState) == 88 and ctypes.alignment(WheelState) == 8

__all__ = [
    "IMU_SERVICE",
    "IMU_EVENT_SERVICE",
    "ESTIMATE_SERVICE",
    "ESTIMATE_EVENT_SERVICE",
    "STATUS_SERVICE",
    "STATUS_EVENT_SERVICE",
    "WHEEL_SERVICE",
    "WHEEL_EVENT_SERVICE",
    "NEW_DATA_EVENT_ID",
    "ATTRIBUTE_MODEL_ID",
    "ATTRIBUTE_CLASS_NAMES",
    "MAX_CLASSES",
    "MAX_WHEELS",
    "ImuSample",
    "TerrainEstimate",
    "Status",
    "WheelState",
]
