#!/usr/bin/env python3
"""Decode ROS 2 bags (MCAP) with two independent Python readers and compare every message with
what the writer says it sent.

    verify_bag.py --expect EXPECT.json [--msg-dir DIR] FILE.mcap [FILE.mcap ...]
    verify_bag.py --partial --expect EXPECT.json FILE.mcap

EXPECT.json (written by the Rust tests, tests/bag_*.rs):
    {"messages": [{"topic": "/t", "type": "pkg/msg/T", "log_time": ns, "publish_time": ns,
                   "msg": {field: value, ...}}, ...],
     "topics": {"/t": {"type": "pkg/msg/T", "qos": [{"history": 1, "depth": 5, ...}]}},
     "compression": "zstd" | "lz4" | "" | null}

Full mode, for each file:
  1. mcap + mcap_ros2 (make_reader, needs summary/footer): profile "ros2"; summary with
     statistics; every channel "cdr" with a "ros2msg" schema named pkg/msg/Type and an
     "offered_qos_profiles" entry; every chunk compressed as expected; every message decoded
     with the schema embedded in the file.
  2. rosbags (AnyReader, one file at a time): messages decoded with the embedded schemas
     (ar.deserialize) AND with a typestore made of Stores.ROS2_JAZZY (the real standard
     interfaces) plus the .msg files of --msg-dir (our symtrack_msgs); re-serialising with that
     typestore must give the recorded bytes (up to <= 3 trailing zero padding bytes); the
     offered QoS parsed by rosbags must equal the expected profiles.
  All messages of all files, sorted by (log_time, topic), must equal EXPECT's messages sorted the
  same way: same count, topic, type, log and publish time, the same set of field names at every
  level, and equal values. Values are compared exactly (floats too: the expected values are the
  writer's values widened to float64, and float32 fields round-trip exactly through JSON that
  way); no tolerance is used.

Partial mode (a file cut short by a crash): mcap's NonSeekingReader decodes messages in file
order until the reader raises at the damaged end (the salvage recipe; make_reader and rosbags
refuse such files). The decoded messages must equal the first N expected messages, where EXPECT
holds exactly the messages that the Rust reader got from the same file.

Prints a JSON report on stdout; exit status 0 only if every check passed.
"""

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


class Mismatch(Exception):
    pass


def field_names(obj):
    if dataclasses.is_dataclass(obj):
        # rosbags declares constants and __msgtype__ as string annotations 'ClassVar[...]',
        # which dataclasses lists as fields.
        return [f.name for f in dataclasses.fields(obj) if not str(f.type).startswith(("ClassVar", "typing.ClassVar"))]
    slots = getattr(type(obj), "__slots__", None)
    if slots is not None:
        return list(slots)
    raise Mismatch(f"cannot list the fields of {type(obj).__name__}")


def plain(v):
    if isinstance(v, np.generic):
        return v.item()
    return v


def compare(expected, actual, where):
    """Exact structural comparison of a JSON value with a decoded ROS message value."""
    if isinstance(expected, dict):
        names = field_names(actual)
        if set(names) != set(expected):
            raise Mismatch(f"{where}: fields {sorted(names)} != expected {sorted(expected)}")
        for k, v in expected.items():
            compare(v, getattr(actual, k), f"{where}.{k}")
        return
    if isinstance(expected, list):
        if isinstance(actual, np.ndarray):
            actual = actual.tolist()
        elif isinstance(actual, (bytes, bytearray)):
            actual = list(actual)
        actual = list(actual)
        if len(actual) != len(expected):
            raise Mismatch(f"{where}: length {len(actual)} != expected {len(expected)}")
        for i, (e, a) in enumerate(zip(expected, actual)):
            compare(e, a, f"{where}[{i}]")
        return
    actual = plain(actual)
    if isinstance(expected, bool) or isinstance(actual, bool):
        ok = isinstance(expected, bool) and isinstance(actual, bool) and expected == actual
    elif isinstance(expected, (int, float)) and isinstance(actual, (int, float)):
        ok = expected == actual
    else:
        ok = type(expected) is type(actual) and expected == actual
    if not ok:
        raise Mismatch(f"{where}: {actual!r} != expected {expected!r}")


def sort_key(m):
    return (m["log_time"], m["topic"])


def compare_all(expected_msgs, got, reader):
    if len(got) != len(expected_msgs):
        raise Mismatch(f"{reader}: {len(got)} messages, expected {len(expected_msgs)}")
    got = sorted(got, key=sort_key)
    for i, (e, g) in enumerate(zip(sorted(expected_msgs, key=sort_key), got)):
        where = f"{reader} message {i} ({e['topic']} @ {e['log_time']})"
        for k in ("topic", "type", "log_time", "publish_time"):
            if k in g and g[k] != e[k]:
                raise Mismatch(f"{where}: {k} {g[k]!r} != expected {e[k]!r}")
        for label, value in g["decoded"]:
            compare(e["msg"], value, f"{where} [{label}]")


def qos_dict(q):
    return {
        "history": q.history.value,
        "depth": q.depth,
        "reliability": q.reliability.value,
        "durability": q.durability.value,
        "deadline": {"sec": q.deadline.sec, "nsec": q.deadline.nsec},
        "lifespan": {"sec": q.lifespan.sec, "nsec": q.lifespan.nsec},
        "liveliness": q.liveliness.value,
        "liveliness_lease_duration": {"sec": q.liveliness_lease_duration.sec, "nsec": q.liveliness_lease_duration.nsec},
        "avoid_ros_namespace_conventions": q.avoid_ros_namespace_conventions,
    }


def typestore(msg_dir, package):
    ts = get_typestore(Stores.ROS2_JAZZY)
    if msg_dir:
        types = {}
        for f in sorted(Path(msg_dir).glob("*.msg")):
            types.update(get_types_from_msg(f.read_text(), f"{package}/msg/{f.stem}"))
        if not types:
            raise Mismatch(f"no .msg files in {msg_dir}")
        ts.register(types)
    return ts


def same_modulo_padding(ours, raw):
    return raw[: len(ours)] == ours and len(raw) - len(ours) <= 3 and not any(raw[len(ours):])


def read_mcap(path, expect):
    out = []
    with path.open("rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory()])
        profile = r.get_header().profile
        if profile != "ros2":
            raise Mismatch(f"{path.name}: profile {profile!r}")
        summ = r.get_summary()
        if summ is None or summ.statistics is None:
            raise Mismatch(f"{path.name}: no summary/statistics")
        for ch in summ.channels.values():
            sc = summ.schemas.get(ch.schema_id)
            if sc is None:
                raise Mismatch(f"{path.name}: channel {ch.topic} without schema")
            if (ch.message_encoding, sc.encoding) != ("cdr", "ros2msg"):
                raise Mismatch(f"{path.name}: {ch.topic}: encodings {(ch.message_encoding, sc.encoding)}")
            if sc.name.count("/") != 2 or "/msg/" not in sc.name:
                raise Mismatch(f"{path.name}: schema name {sc.name!r}")
            if "offered_qos_profiles" not in ch.metadata:
                raise Mismatch(f"{path.name}: {ch.topic}: no offered_qos_profiles")
            t = expect.get("topics", {}).get(ch.topic)
            if t is not None and t["type"] != sc.name:
                raise Mismatch(f"{path.name}: {ch.topic}: type {sc.name} != {t['type']}")
        want = expect.get("compression")
        if summ.statistics.message_count and not summ.chunk_indexes:
            raise Mismatch(f"{path.name}: messages but no chunk indexes")
        if want is not None:
            bad = {ci.compression for ci in summ.chunk_indexes} - {want}
            if bad:
                raise Mismatch(f"{path.name}: chunk compression {bad} != {want!r}")
        for schema, channel, message, decoded in r.iter_decoded_messages(log_time_order=False):
            out.append({"topic": channel.topic, "type": schema.name, "log_time": message.log_time,
                        "publish_time": message.publish_time, "decoded": [("mcap_ros2", decoded)]})
        if len(out) != summ.statistics.message_count:
            raise Mismatch(f"{path.name}: decoded {len(out)} != statistics {summ.statistics.message_count}")
        chunks = len(summ.chunk_indexes)
    return out, chunks


def read_rosbags(path, ts, expect):
    out = []
    reencoded = 0
    with AnyReader([path], default_typestore=ts) as ar:
        for conn in ar.connections:
            t = expect.get("topics", {}).get(conn.topic)
            if t is None:
                continue
            if conn.msgtype != t["type"]:
                raise Mismatch(f"rosbags {path.name}: {conn.topic} type {conn.msgtype} != {t['type']}")
            if "qos" in t:
                got = [qos_dict(q) for q in conn.ext.offered_qos_profiles]
                if got != t["qos"]:
                    raise Mismatch(f"rosbags {path.name}: {conn.topic} QoS {got} != {t['qos']}")
        for conn, t, raw in ar.messages():
            emb = ar.deserialize(raw, conn.msgtype)
            ours = ts.deserialize_cdr(raw, conn.msgtype)
            if not same_modulo_padding(bytes(ts.serialize_cdr(ours, conn.msgtype)), bytes(raw)):
                raise Mismatch(f"rosbags {path.name}: {conn.topic} @ {t}: re-encoding differs from the recorded bytes")
            reencoded += 1
            out.append({"topic": conn.topic, "type": conn.msgtype, "log_time": t,
                        "decoded": [("rosbags embedded schema", emb), ("rosbags msg/ + Jazzy typestore", ours)]})
    return out, reencoded


def full(args, expect):
    ts = typestore(args.msg_dir, args.package)
    m_all, r_all, chunks, reencoded = [], [], 0, 0
    for p in map(Path, args.files):
        m, c = read_mcap(p, expect)
        m_all += m
        chunks += c
        r, n = read_rosbags(p, ts, expect)
        r_all += r
        reencoded += n
    compare_all(expect["messages"], m_all, "mcap_ros2")
    compare_all(expect["messages"], r_all, "rosbags")
    return {"ok": True, "files": len(args.files), "chunks": chunks, "mcap_ros2_messages": len(m_all),
            "rosbags_messages": len(r_all), "rosbags_reencoded_equal": reencoded}


def partial(args, expect):
    if len(args.files) != 1:
        raise Mismatch("--partial takes one file")
    got, stop = [], None
    with open(args.files[0], "rb") as f:
        try:
            for schema, channel, message, decoded in NonSeekingReader(
                    f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=False):
                got.append({"topic": channel.topic, "type": schema.name, "log_time": message.log_time,
                            "publish_time": message.publish_time, "decoded": [("mcap_ros2 NonSeekingReader", decoded)]})
        except Exception as e:  # the damaged end
            stop = f"{type(e).__name__}: {e}"
    compare_all(expect["messages"], got, "mcap_ros2 partial")
    return {"ok": True, "mcap_ros2_messages": len(got), "stopped": stop}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--expect", required=True)
    ap.add_argument("--msg-dir", default=None, help="directory of symtrack_msgs .msg files")
    ap.add_argument("--package", default="symtrack_msgs", help="package of the --msg-dir types")
    ap.add_argument("--partial", action="store_true")
    ap.add_argument("files", nargs="+")
    args = ap.parse_args()
    expect = json.loads(Path(args.expect).read_text())
    try:
        report = partial(args, expect) if args.partial else full(args, expect)
    except Mismatch as e:
        print(json.dumps({"ok": False, "error": str(e)}))
        print(f"MISMATCH: {e}", file=sys.stderr)
        sys.exit(1)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
