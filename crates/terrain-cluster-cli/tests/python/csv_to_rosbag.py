"""Writes the samples of a BorealTC IMU CSV as a rosbag2 bag (metadata.yaml
v9 + MCAP storage) with the `rosbags` library, for terrain-cluster's tests.

Usage: python3 csv_to_rosbag.py IMU_CSV OUT_DIR

OUT_DIR must not exist. Topics:
  /imu      sensor_msgs/msg/Imu, one message per CSV row: header.stamp = the
            row's time in ns (rounded as terrain-eval rounds it), the log time
            0.5 ms later (a recorder's receive time)
  /chatter  std_msgs/msg/String, a few messages of another schema
The values are the CSV's decimals parsed by Python's float(), which rounds
correctly, as terrain-eval's parser does, so both sides hold the same f64.
"""

import csv
import math
import sys

import numpy as np
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore


def stamp_ns(seconds: float) -> int:
    # terrain-eval: (t * 1e9).round() as u64, i.e. halves away from zero
    # (Python's round() would take halves to even).
    x = seconds * 1e9
    f = math.floor(x)
    return int(f + 1 if x - f >= 0.5 else f)


def main() -> None:
    src, out = sys.argv[1], sys.argv[2]
    ts = get_typestore(Stores.ROS2_HUMBLE)
    Imu = ts.types["sensor_msgs/msg/Imu"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    Quaternion = ts.types["geometry_msgs/msg/Quaternion"]
    Vector3 = ts.types["geometry_msgs/msg/Vector3"]
    String = ts.types["std_msgs/msg/String"]
    imu_type = "sensor_msgs/msg/Imu"
    zeros = np.zeros(9, dtype=np.float64)
    with open(src, newline="") as f, Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        c_imu = writer.add_connection("/imu", imu_type, typestore=ts)
        c_chat = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        for i, row in enumerate(csv.DictReader(f)):
            t = stamp_ns(float(row["time"]))
            msg = Imu(
                header=Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id="imu_link"),
                orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                orientation_covariance=zeros,
                angular_velocity=Vector3(x=float(row["wx"]), y=float(row["wy"]), z=float(row["wz"])),
                angular_velocity_covariance=zeros,
                linear_acceleration=Vector3(x=float(row["ax"]), y=float(row["ay"]), z=float(row["az"])),
                linear_acceleration_covariance=zeros,
            )
            writer.write(c_imu, t + 500_000, ts.serialize_cdr(msg, imu_type))
            if i % 1000 == 0:
                writer.write(c_chat, t, ts.serialize_cdr(String(data=f"row {i}"), "std_msgs/msg/String"))
    print("ok")


if __name__ == "__main__":
    main()
