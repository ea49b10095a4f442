"""A Python wheel process: publishes WheelState readings on the daemon's
wheel service with the `iceoryx2` package and the ctypes mirror
`terrain_msgs.py`, as a robot's wheel driver would.

Usage: python3 publish_wheels.py SERVICE_BASE COUNT TIMEOUT_S

Opens BASE/wheel (retrying until the daemon has created it) and sends COUNT
four-wheel readings: reading k has seq k, timestamp 1e9 + k * 50 ms,
velocity [0.5 + k/64, 0.25 - k/128, 1 + k/32, -k/16] (front_left,
front_right, rear_left, rear_right) and effort [2, 3, 4, 5] + k/8. Prints
`sent COUNT`.
"""

import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "crates", "terrain-msgs", "python"))

import iceoryx2 as iox2  # noqa: E402
import terrain_msgs as tm  # noqa: E402


def reading(k):
    velocity = [0.5 + k / 64, 0.25 - k / 128, 1 + k / 32, -k / 16]
    effort = [2 + k / 8, 3 + k / 8, 4 + k / 8, 5 + k / 8]
    return tm.WheelState.new(1_000_000_000 + k * 50_000_000, k, velocity, effort)


def main():
    base, count, timeout = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    deadline = time.time() + timeout
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    name = iox2.ServiceName.new(base + "/wheel")
    service = None
    while service is None:
        try:
            service = node.service_builder(name).publish_subscribe(tm.WheelState).open()
        except Exception:
            if time.time() > deadline:
                raise
            time.sleep(0.05)
    publisher = service.publisher_builder().create()
    # The daemon's subscriber exists (it created the service); let it see us.
    publisher.update_connections()
    time.sleep(0.1)
    for k in range(count):
        publisher.send_copy(reading(k))
        time.sleep(0.002)
    time.sleep(0.2)
    print(f"sent {count}")


if __name__ == "__main__":
    main()
