"""A Python client of the terrain daemon: subscribes to the estimate service
with the `iceoryx2` package and the ctypes mirror `terrain_msgs.py`, and
prints the estimates it received as one JSON list.

Usage: python3 subscribe_estimates.py SERVICE_BASE COUNT TIMEOUT_S READY_FILE

Opens BASE/estimate (retrying until the daemon has created it), touches
READY_FILE, then takes estimates until COUNT arrived or TIMEOUT_S passed.
"""

import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "crates", "terrain-msgs", "python"))

import iceoryx2 as iox2  # noqa: E402
import terrain_msgs as tm  # noqa: E402


def main():
    base, count, timeout, ready = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    deadline = time.time() + timeout
    node = iox2.NodeBuilder.new().create(iox2.ServiceType.Ipc)
    name = iox2.ServiceName.new(base + "/estimate")
    service = None
    while service is None:
        try:
            service = node.service_builder(name).publish_subscribe(tm.TerrainEstimate).open()
        except Exception:
            if time.time() > deadline:
                raise
            time.sleep(0.05)
    subscriber = service.subscriber_builder().create()
    open(ready, "w").close()
    out = []
    while len(out) < count and time.time() < deadline:
        sample = subscriber.receive()
        if sample is None:
            time.sleep(0.001)
            continue
        e = tm.TerrainEstimate.from_buffer_copy(sample.payload().contents)
        sample.delete()
        out.append(
            {
                "window_start_ns": e.window_start_ns,
                "window_end_ns": e.window_end_ns,
                "seq": e.seq,
                "model_id": e.model_id,
                "class": getattr(e, "class"),
                "filtered_class": e.filtered_class,
                "confidence": e.confidence,
                "posterior": e.posterior_list(),
                "flags": e.flags,
            }
        )
    print(json.dumps(out))


if __name__ == "__main__":
    main()
