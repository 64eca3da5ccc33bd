"""Checks of a recording.mcap with the `mcap` Python library (the independent reader),
against the same run's samples.csv and can.log. Used by tests/recording and, in the VM, by
tests/socketcan/mcap_check.py."""

import csv
import json
import struct

from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk

STATE, CAN, STATS, EVENTS = "/rig/state", "/rig/can", "/rig/stats", "/rig/events"
PY_TYPES = {"integer": (int,), "number": (int, float), "boolean": (bool,), "string": (str,),
            "array": (list,)}


def read(path):
    """(summary, {topic: [(log_time, decoded json)]}, {topic: schema}) of a finished file."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        messages, schemas = {}, {}
        for schema, channel, message in reader.iter_messages():
            schemas[channel.topic] = json.loads(schema.data)
            messages.setdefault(channel.topic, []).append(
                (message.log_time, json.loads(message.data), message.sequence))
    return summary, messages, schemas


def chunks(path):
    """[[(topic, log_time)] of each chunk's messages], chunk by chunk as the file holds them."""
    topics, out = {}, []
    with open(path, "rb") as f:
        for record in StreamReader(f, emit_chunks=True).records:
            if isinstance(record, Channel):
                topics[record.id] = record.topic
            if not isinstance(record, Chunk):
                continue
            messages = []
            for r in breakup_chunk(record, validate_crc=True):
                if isinstance(r, Channel):
                    topics[r.id] = r.topic
                elif isinstance(r, Message):
                    messages.append((topics[r.channel_id], r.log_time))
            out.append(messages)
    return out


def read_partial(path):
    """Messages of a file cut short (no summary): read in order up to where it breaks, and
    what the reader raised there (None: the file ended cleanly)."""
    messages, error = {}, None
    with open(path, "rb") as f:
        reader = NonSeekingReader(f, validate_crcs=True)
        try:
            # In file order: log-time order would wait for the (missing) end.
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                messages.setdefault(channel.topic, []).append(
                    (message.log_time, json.loads(message.data), message.sequence))
        except Exception as e:  # the truncated tail: the docs name what the reader says
            error = e
    return messages, error


def check_schema(schema, message):
    assert schema["type"] == "object"
    props = schema["properties"]
    assert set(message) == set(props) == set(schema["required"]), (set(message), set(props))
    for key, value in message.items():
        kinds = props[key]["type"]
        kinds = kinds if isinstance(kinds, list) else [kinds]
        ok = any(value is None if k == "null" else
                 isinstance(value, PY_TYPES[k]) and (k == "boolean") == isinstance(value, bool)
                 for k in kinds)
        assert ok, (key, value, kinds)


def check_nested(schema, value, path="$"):
    """A value against a JSON schema of objects, arrays, integers, numbers and strings (every
    property required where the schema says so)."""
    kind = schema.get("type")
    if kind == "object":
        assert isinstance(value, dict), (path, value)
        assert set(schema.get("required", [])) <= set(value) <= set(schema["properties"]), \
            (path, sorted(value), sorted(schema["properties"]))
        for k, v in value.items():
            check_nested(schema["properties"][k], v, f"{path}.{k}")
    elif kind == "array":
        assert isinstance(value, list), (path, value)
        for i, v in enumerate(value):
            check_nested(schema["items"], v, f"{path}[{i}]")
    elif kind is not None:
        kinds = kind if isinstance(kind, list) else [kind]
        assert any(value is None if k == "null" else
                   isinstance(value, PY_TYPES[k]) and not isinstance(value, bool) or
                   (k == "boolean" and isinstance(value, bool)) for k in kinds), (path, value, kinds)
        if "minimum" in schema:
            assert value >= schema["minimum"], (path, value)
        if "maximum" in schema:
            assert value <= schema["maximum"], (path, value)


def samples_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def bits(x):
    return struct.pack("<d", float(x))


def check_row(m, row, integer):
    """A state message against its samples.csv row: integer columns equal, float columns to the
    bit (the same double, -0.0 included)."""
    assert list(m) == list(row), "the columns and their order"
    for k, text in row.items():
        if k in integer:
            assert m[k] == int(text) and not isinstance(m[k], bool), (k, m[k], text)
        else:
            assert bits(m[k]) == bits(text), (k, m[k], text)


def check_state(messages, rows, schema, epoch_ns=0):
    """Every state message equals its samples.csv row (check_row); its MCAP sequence number is
    the sample's; log time = simulated time in ns, increasing."""
    assert len(messages) == len(rows), (len(messages), len(rows))
    integer = {k for k, p in schema["properties"].items() if p["type"] == "integer"}
    last = -1
    for (log_time, m, sequence), row in zip(messages, rows):
        check_row(m, row, integer)
        assert sequence == int(row["sequence"]) % 2**32, (sequence, row["sequence"])
        assert log_time == epoch_ns + round(float(row["sim_time_s"]) * 1e9), (log_time, row["sim_time_s"])
        assert log_time > last
        last = log_time


def candump_lines(path):
    """(time_us, interface, id, extended, fd, data bytes, direction) of each can.log line."""
    out = []
    with open(path) as f:
        for line in f:
            parts = line.split()
            t = parts[0].strip("()")
            sec, usec = t.split(".")
            iface, frame = parts[1], parts[2]
            direction = parts[3] if len(parts) > 3 else "T"
            if "##" in frame:
                ident, rest = frame.split("##")
                data, fd = bytes.fromhex(rest[1:]), True
            else:
                ident, rest = frame.split("#")
                data, fd = bytes.fromhex(rest), False
            out.append((int(sec) * 1_000_000 + int(usec), iface, int(ident, 16), len(ident) == 8,
                        fd, data, direction))
    return out


def check_can(messages, lines):
    """Every can.log line is the CAN message of the same index: time, bus, ID, format, data,
    direction (candump's R for received, T for sent)."""
    assert len(messages) == len(lines), (len(messages), len(lines))
    for (log_time, m, _), (t_us, iface, ident, extended, fd, data, direction) in zip(messages, lines):
        assert (m["id"], m["extended"], m["fd"], bytes(m["data"]), m["interface"]) == \
            (ident, extended, fd, data, iface), (m, ident, data)
        assert m["len"] == len(data)
        assert {"sent": "T", "received": "R"}[m["direction"]] == direction, (m["direction"], direction)
        assert abs(log_time / 1000 - t_us) <= 1, (log_time, t_us)
        assert abs(m["time_s"] * 1e6 - t_us) <= 1, (m["time_s"], t_us)
