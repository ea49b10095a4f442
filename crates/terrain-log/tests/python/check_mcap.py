"""Reads an MCAP file with the Python `mcap` package (an independent reader)
and prints what it found as JSON, for terrain-log's tests.

Usage: python3 check_mcap.py PATH complete|partial

complete: the file must be whole. StreamReader(validate_crcs=True) walks every
  record (chunk and data-section CRCs checked), then make_reader (summary and
  index) decodes every message: sensor_msgs/msg/Imu through mcap-ros2-support,
  json as JSON. Message counts must match the summary statistics.
partial: the file may be cut or its writer killed. StreamReader with CRC
  validation reads records until the first error, which is reported.

Output: {"messages": n, "topics": {topic: count}, "imu": {topic: [[stamp_ns,
log_time, ax, ay, az, gx, gy, gz, frame_id], ...]}, "joint_states": {topic:
[[stamp_ns, log_time, frame_id, [name...], [position...], [velocity...],
[effort...]], ...]} (sensor_msgs/msg/JointState through mcap-ros2-support; a
NaN is the string "NaN", JSON has none), "json": {topic: [obj, ...]},
"error": null or "Type: text"}
"""

import json
import sys

from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.reader import make_reader
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory


class JsonDecoderFactory(McapDecoderFactory):
    def decoder_for(self, message_encoding, schema):
        if message_encoding == "json":
            return lambda data: json.loads(data)
        return None


class Collector:
    def __init__(self):
        self.messages = 0
        self.topics = {}
        self.imu = {}
        self.joint_states = {}
        self.json = {}

    def add(self, topic, schema_name, log_time, decoded):
        self.messages += 1
        self.topics[topic] = self.topics.get(topic, 0) + 1
        if schema_name == "sensor_msgs/msg/Imu":
            s = decoded.header.stamp
            a, g = decoded.linear_acceleration, decoded.angular_velocity
            self.imu.setdefault(topic, []).append(
                [s.sec * 10**9 + s.nanosec, log_time, a.x, a.y, a.z, g.x, g.y, g.z, decoded.header.frame_id]
            )
        elif schema_name == "sensor_msgs/msg/JointState":
            s = decoded.header.stamp
            num = lambda xs: [x if x == x else "NaN" for x in xs]
            self.joint_states.setdefault(topic, []).append(
                [s.sec * 10**9 + s.nanosec, log_time, decoded.header.frame_id, list(decoded.name),
                 num(decoded.position), num(decoded.velocity), num(decoded.effort)]
            )
        elif isinstance(decoded, (dict, list)):
            self.json.setdefault(topic, []).append(decoded)


def complete(path, out):
    with open(path, "rb") as f:
        for _ in StreamReader(f, validate_crcs=True).records:
            pass
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[Ros2DecoderFactory(), JsonDecoderFactory()])
        summary = reader.get_summary()
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            out.add(channel.topic, schema.name if schema else "", message.log_time, decoded)
        stats = summary.statistics
        if stats.message_count != out.messages:
            raise RuntimeError(f"summary says {stats.message_count} messages, read {out.messages}")


def partial(path, out):
    schemas, channels, decoders = {}, {}, {}
    factories = [Ros2DecoderFactory(), JsonDecoderFactory()]
    with open(path, "rb") as f:
        for record in StreamReader(f, validate_crcs=True).records:
            if isinstance(record, Schema):
                schemas[record.id] = record
            elif isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, Message):
                channel = channels[record.channel_id]
                schema = schemas.get(channel.schema_id)
                if record.channel_id not in decoders:
                    for factory in factories:
                        d = factory.decoder_for(channel.message_encoding, schema)
                        if d is not None:
                            decoders[record.channel_id] = d
                            break
                decoded = decoders[record.channel_id](record.data)
                out.add(channel.topic, schema.name if schema else "", record.log_time, decoded)


def main():
    path, mode = sys.argv[1], sys.argv[2]
    out = Collector()
    error = None
    try:
        complete(path, out) if mode == "complete" else partial(path, out)
    except Exception as e:  # reported, the Rust test decides
        error = f"{type(e).__name__}: {e}"
    print(json.dumps({"messages": out.messages, "topics": out.topics, "imu": out.imu, "joint_states": out.joint_states, "json": out.json, "error": error}))


if __name__ == "__main__":
    main()
