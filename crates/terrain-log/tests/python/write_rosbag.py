"""Writes a rosbag2 bag (metadata.yaml v9 + MCAP storage) with the `rosbags`
library, for terrain-log's reader tests.

Usage: python3 write_rosbag.py OUT_DIR

OUT_DIR must not exist. Topics:
  /imu      3000 sensor_msgs/msg/Imu at 100 Hz, frame "imu_link"
  /imu_alt   300 sensor_msgs/msg/Imu at 10 Hz, frame "imu"
  /chatter    10 std_msgs/msg/String (a topic of the wrong schema)
Values follow value(topic, i) below, which the Rust test repeats exactly
(only + and * of exactly representable inputs, so both sides round alike).
The log time of each message equals its header stamp, except on /imu where
it is the stamp + 0.5 ms (recorder receive time), so tests can tell them apart.
"""

import sys

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore

T0_NS = 1_700_000_000_000_000_000


def value(topic: int, i: int, k: int) -> float:
    return (topic + 1) * 0.5 + i * 0.001 + k * 0.125


def imu(ts, stamp_ns: int, frame: str, topic: int, i: int):
    Imu = ts.types["sensor_msgs/msg/Imu"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    v = [value(topic, i, k) for k in range(37)]
    return Imu(
        header=Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame),
        orientation=Quaternion(x=v[0], y=v[1], z=v[2], w=v[3]),
        orientation_covariance=np.array(v[4:13], dtype=np.float64),
        angular_velocity=Vector3(x=v[13], y=v[14], z=v[15]),
        angular_velocity_covariance=np.array(v[16:25], dtype=np.float64),
        linear_acceleration=Vector3(x=v[25], y=v[26], z=v[27]),
        linear_acceleration_covariance=np.array(v[28:37], dtype=np.float64),
    )


def main() -> None:
    out = sys.argv[1]
    ts = get_typestore(Stores.ROS2_HUMBLE)
    imu_type = "sensor_msgs/msg/Imu"
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        c_imu = writer.add_connection("/imu", imu_type, typestore=ts)
        c_alt = writer.add_connection("/imu_alt", imu_type, typestore=ts)
        c_chat = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        String = ts.types["std_msgs/msg/String"]
        for i in range(3000):
            stamp = T0_NS + i * 10_000_000
            writer.write(c_imu, stamp + 500_000, ts.serialize_cdr(imu(ts, stamp, "imu_link", 0, i), imu_type))
            if i % 10 == 0:
                j = i // 10
                writer.write(c_alt, stamp, ts.serialize_cdr(imu(ts, stamp, "imu", 1, j), imu_type))
            if i % 300 == 0:
                msg = String(data=f"hello {i}")
                writer.write(c_chat, stamp, ts.serialize_cdr(msg, "std_msgs/msg/String"))
    print("ok")


if __name__ == "__main__":
    main()
