"""Writes a rosbag2 bag (metadata.yaml v9 + MCAP storage) with the `rosbags`
library, for terrain-log's reader tests.

Usage: python3 write_rosbag.py OUT_DIR [--wheels]

OUT_DIR must not exist. Topics:
  /imu      3000 sensor_msgs/msg/Imu at 100 Hz, frame "imu_link"
  /imu_alt   300 sensor_msgs/msg/Imu at 10 Hz, frame "imu"
  /chatter    10 std_msgs/msg/String (a topic of the wrong schema)
With --wheels, also (a robot's wheel odometry, ROS 2 convention):
  /joint_states  600 sensor_msgs/msg/JointState at 20 Hz, frame "base_link",
                 names ["right_wheel_joint", "left_wheel_joint"] (right first,
                 so a reader must map by name), velocity and effort from
                 value(2, j, k) with k = 0, 1 velocity right, left and k = 2, 3
                 effort right, left; log time = stamp + 1 ms. Bad on purpose:
                 j = 100 velocity and effort empty, j = 200 effort of length 1,
                 j = 300 five joints, j = 400 velocity[1] NaN (kept: a value).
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


def joint_state(ts, stamp_ns: int, j: int):
    JointState = ts.types["sensor_msgs/msg/JointState"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    names = ["right_wheel_joint", "left_wheel_joint"]
    velocity = [value(2, j, 0), value(2, j, 1)]
    effort = [value(2, j, 2), value(2, j, 3)]
    if j == 100:
        velocity, effort = [], []
    elif j == 200:
        effort = effort[:1]
    elif j == 300:
        names = names + ["arm_1", "arm_2", "arm_3"]
        velocity = velocity + [0.0] * 3
        effort = effort + [0.0] * 3
    elif j == 400:
        velocity[1] = float("nan")
    return JointState(
        header=Header(stamp=Time(sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id="base_link"),
        name=names,
        position=np.array([], dtype=np.float64),
        velocity=np.array(velocity, dtype=np.float64),
        effort=np.array(effort, dtype=np.float64),
    )


def main() -> None:
    out = sys.argv[1]
    wheels = "--wheels" in sys.argv[2:]
    ts = get_typestore(Stores.ROS2_HUMBLE)
    imu_type = "sensor_msgs/msg/Imu"
    with Writer(out, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        c_imu = writer.add_connection("/imu", imu_type, typestore=ts)
        c_alt = writer.add_connection("/imu_alt", imu_type, typestore=ts)
        c_chat = writer.add_connection("/chatter", "std_msgs/msg/String", typestore=ts)
        String = ts.types["std_msgs/msg/String"]
        js_type = "sensor_msgs/msg/JointState"
        c_js = writer.add_connection("/joint_states", js_type, typestore=ts) if wheels else None
        for i in range(3000):
            stamp = T0_NS + i * 10_000_000
            writer.write(c_imu, stamp + 500_000, ts.serialize_cdr(imu(ts, stamp, "imu_link", 0, i), imu_type))
            if i % 10 == 0:
                j = i // 10
                writer.write(c_alt, stamp, ts.serialize_cdr(imu(ts, stamp, "imu", 1, j), imu_type))
            if wheels and i % 5 == 0:
                j = i // 5
                # Between two IMU samples (stamp + 2.5 ms), received 1 ms later.
                js_stamp = stamp + 2_500_000
                writer.write(c_js, js_stamp + 1_000_000, ts.serialize_cdr(joint_state(ts, js_stamp, j), js_type))
            if i % 300 == 0:
                msg = String(data=f"hello {i}")
                writer.write(c_chat, stamp, ts.serialize_cdr(msg, "std_msgs/msg/String"))
    print("ok")


if __name__ == "__main__":
    main()
