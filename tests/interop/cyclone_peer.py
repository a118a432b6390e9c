#!/usr/bin/env python3
"""Independent DDS peer for tests/node_cyclone.rs: Eclipse Cyclone DDS (pip `cyclonedds`).

    cyclone_peer.py SCENARIO.json RESULT.json

SCENARIO.json (written by the Rust test):
    {"t0_unix_ns": int,                       # wall time of send_at_offset_s = 0
     "settle_s": float,                       # wait this long after all endpoints matched
     "match_timeout_s": float, "result_timeout_s": float,
     "expect": {"deviations": n, "measured": n, "predicted": n},
     "messages": [{"topic": "/symtrack/acceleration",
                   "type": "symtrack_msgs/msg/AccelerationBlock",
                   "send_at_offset_s": float, "fields": {...}}, ...]}
    Field names and nesting are those of the .msg files; a float field given as null is NaN.

The peer creates one writer per input topic (QoS as the node subscribes: acceleration best
effort, events reliable) and one reader per output topic of the node, waits until every
writer and reader has matched the node (samples written before matching are lost), waits
`settle_s` more, then publishes every message at wall time max(t0, start) + send_at_offset_s
(in real time; `late_s` in the result says how far behind t0 it started). It keeps reading the
outputs until the expected counts arrived (or result_timeout_s after the last send), and writes

RESULT.json:
    {"matched_after_s": float, "late_s": float, "sent": int, "send_lag_max_s": float,
     "received": {"/symtrack/spectrum_deviation": [msg, ...], "/symtrack/measured_bands": [...],
                  "/symtrack/predicted_bands": [...], "/diagnostics": [...]}}
    Each msg is the received sample as nested objects with the .msg field names. Every float is
    written as a JSON *string* holding Python's repr() of the value ("0.1", "1e-05", "nan",
    "inf", "-0.0"): exact and NaN-safe for any reader that parses strings as IEEE doubles
    (plain JSON numbers are not: NaN is not JSON, and some JSON parsers round). Integers and
    booleans are JSON numbers/booleans, uint8 sequences lists of ints.

Exit status 0 only if at least `expect.deviations` SpectrumDeviation samples arrived.
"""

import dataclasses
import json
import math
import sys
import time
from dataclasses import dataclass

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
import cyclonedds.idl.annotations as annotate
from cyclonedds.idl.types import float32, float64, int32, sequence, uint8, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration


def ros(cls):
    """A final (XCDR1) struct, like the DDS types rosidl generates."""
    return dataclass(annotate.final(cls))


# ---------------------------------------------------------------- standard interfaces
@ros
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@ros
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_
    frame_id: str


@ros
class KeyValue_(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str
    value: str


@ros
class DiagnosticStatus_(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: uint8  # .msg `byte` = IDL octet: one byte on the wire, like uint8
    name: str
    message: str
    hardware_id: str
    values: sequence[KeyValue_]


@ros
class DiagnosticArray_(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header_
    status: sequence[DiagnosticStatus_]


# ---------------------------------------------------------------- symtrack_msgs (msg/msg/*.msg)
@ros
class AccelerationBlock_(IdlStruct, typename="symtrack_msgs::msg::dds_::AccelerationBlock_"):
    header: Header_
    sensor_id: str
    axis: uint8
    sample_rate_hz: float64
    sequence: uint64
    full_scale_mps2: float32
    samples_mps2: sequence[float32]


@ros
class TrainPassage_(IdlStruct, typename="symtrack_msgs::msg::dds_::TrainPassage_"):
    header: Header_
    passage_id: str
    train_id: str
    vehicle_type: str
    speed_mps: float64
    direction: uint8
    passage_start: Time_
    passage_end: Time_
    axle_loads_n: sequence[float64]


@ros
class TrackState_(IdlStruct, typename="symtrack_msgs::msg::dds_::TrackState_"):
    header: Header_
    section_id: str
    pad_temperature_c: float64
    generator_installed: bool
    irregularity_class: str


@ros
class PsdBands_(IdlStruct, typename="symtrack_msgs::msg::dds_::PsdBands_"):
    header: Header_
    passage_id: str
    channel: str
    band_centre_hz: sequence[float64]
    band_lower_hz: sequence[float64]
    band_upper_hz: sequence[float64]
    predicted_psd: sequence[float64]
    lower_psd: sequence[float64]
    upper_psd: sequence[float64]
    measured_psd: sequence[float64]


@ros
class SpectrumDeviation_(IdlStruct, typename="symtrack_msgs::msg::dds_::SpectrumDeviation_"):
    header: Header_
    passage_id: str
    sensor_id: str
    band_centre_hz: sequence[float64]
    band_lower_hz: sequence[float64]
    band_upper_hz: sequence[float64]
    measured_psd: sequence[float64]
    predicted_psd: sequence[float64]
    ratio_db: sequence[float64]
    lower_bound_db: sequence[float64]
    upper_bound_db: sequence[float64]
    flag: sequence[uint8]
    severity: sequence[uint8]
    n_tested: uint32
    n_flagged: uint32
    verdict: uint8


# ---------------------------------------------------------------- JSON → messages
def f64(v):
    return math.nan if v is None else float(v)


def time_(d):
    return Time_(sec=int(d["sec"]), nanosec=int(d["nanosec"]))


def header_(d):
    return Header_(stamp=time_(d["stamp"]), frame_id=d["frame_id"])


def acceleration_block(f):
    return AccelerationBlock_(
        header=header_(f["header"]),
        sensor_id=f["sensor_id"],
        axis=int(f["axis"]),
        sample_rate_hz=f64(f["sample_rate_hz"]),
        sequence=int(f["sequence"]),
        full_scale_mps2=f64(f["full_scale_mps2"]),
        samples_mps2=[f64(x) for x in f["samples_mps2"]],
    )


def train_passage(f):
    return TrainPassage_(
        header=header_(f["header"]),
        passage_id=f["passage_id"],
        train_id=f["train_id"],
        vehicle_type=f["vehicle_type"],
        speed_mps=f64(f["speed_mps"]),
        direction=int(f["direction"]),
        passage_start=time_(f["passage_start"]),
        passage_end=time_(f["passage_end"]),
        axle_loads_n=[f64(x) for x in f["axle_loads_n"]],
    )


def track_state(f):
    return TrackState_(
        header=header_(f["header"]),
        section_id=f["section_id"],
        pad_temperature_c=f64(f["pad_temperature_c"]),
        generator_installed=bool(f["generator_installed"]),
        irregularity_class=f["irregularity_class"],
    )


INPUT_TYPES = {
    "symtrack_msgs/msg/AccelerationBlock": (AccelerationBlock_, acceleration_block),
    "symtrack_msgs/msg/TrainPassage": (TrainPassage_, train_passage),
    "symtrack_msgs/msg/TrackState": (TrackState_, track_state),
}

OUTPUTS = {
    "/symtrack/spectrum_deviation": SpectrumDeviation_,
    "/symtrack/measured_bands": PsdBands_,
    "/symtrack/predicted_bands": PsdBands_,
    "/diagnostics": DiagnosticArray_,
}


# ---------------------------------------------------------------- messages → JSON
def to_json(v):
    if dataclasses.is_dataclass(v):
        return {f.name: to_json(getattr(v, f.name)) for f in dataclasses.fields(v)}
    if isinstance(v, bool):
        return v
    if isinstance(v, int):
        return v
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, str):
        return v
    if isinstance(v, (bytes, bytearray)):
        return list(v)
    if isinstance(v, (list, tuple)):
        return [to_json(x) for x in v]
    raise TypeError(f"cannot write {type(v).__name__} {v!r}")


def log(msg):
    print(f"cyclone_peer: {msg}", file=sys.stderr, flush=True)


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    with open(sys.argv[1]) as fh:
        scenario = json.load(fh)
    t_begin = time.time()
    dp = DomainParticipant(0)
    # Reliable (the node is started with node.qos.sensor_data.reliability=reliable): the test
    # compares the node's outputs with the library bit for bit, so no block may be lost.
    sensor_qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(1000))
    event_qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(10))
    # Track state is latched (the node subscribes it transient local by default).
    track_qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.TransientLocal,
                    Policy.History.KeepLast(1))
    # Keep every output sample until taken (the loop takes every few ms).
    output_qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepLast(1000))

    writers = {}
    for m in scenario["messages"]:
        topic, type_name = m["topic"], m["type"]
        if topic in writers:
            continue
        cls, _ = INPUT_TYPES[type_name]
        qos = sensor_qos if cls is AccelerationBlock_ else track_qos if type_name.endswith("/TrackState") else event_qos
        writers[topic] = DataWriter(dp, Topic(dp, "rt" + topic, cls), qos=qos)
    readers = {t: DataReader(dp, Topic(dp, "rt" + t, cls), qos=output_qos) for t, cls in OUTPUTS.items()}
    received = {t: [] for t in OUTPUTS}

    def take_all():
        for t, r in readers.items():
            while True:
                got = [s for s in r.take(N=100) if isinstance(s, OUTPUTS[t])]  # skip InvalidSample
                received[t] += got
                if not got:
                    break

    # Wait for discovery: every writer and reader matched with the node.
    deadline = t_begin + float(scenario.get("match_timeout_s", 30.0))
    while True:
        pending = [f"writer {t}" for t, w in writers.items() if not w.get_matched_subscriptions()]
        pending += [f"reader {t}" for t, r in readers.items() if not r.get_matched_publications()]
        if not pending:
            break
        if time.time() > deadline:
            log(f"not matched after {time.time() - t_begin:.1f} s: {', '.join(pending)}")
            return 1
        time.sleep(0.01)
    matched_after = time.time() - t_begin
    log(f"all {len(writers)} writers and {len(readers)} readers matched after {matched_after:.3f} s")
    settle_until = time.time() + float(scenario.get("settle_s", 0.5))
    while time.time() < settle_until:
        take_all()
        time.sleep(0.01)

    t0 = scenario["t0_unix_ns"] / 1e9
    start = max(t0, time.time())
    late = start - t0
    if late > 0:
        log(f"started {late:.3f} s after t0: messages go out shifted by that much")

    msgs = sorted(scenario["messages"], key=lambda m: m["send_at_offset_s"])
    built = [(writers[m["topic"]], INPUT_TYPES[m["type"]][1](m["fields"]), start + m["send_at_offset_s"]) for m in msgs]
    lag_max = 0.0
    for w, sample, at in built:
        while True:
            now = time.time()
            if now >= at:
                break
            take_all()
            time.sleep(min(0.005, max(0.0, at - time.time())))
        lag_max = max(lag_max, time.time() - at)
        w.write(sample)
    log(f"sent {len(built)} messages in {time.time() - start:.3f} s (max send lag {lag_max * 1e3:.1f} ms)")

    expect = scenario.get("expect", {})
    want = {
        "/symtrack/spectrum_deviation": int(expect.get("deviations", 0)),
        "/symtrack/measured_bands": int(expect.get("measured", 0)),
        "/symtrack/predicted_bands": int(expect.get("predicted", 0)),
    }
    deadline = time.time() + float(scenario.get("result_timeout_s", 30.0))
    while time.time() < deadline:
        take_all()
        if all(len(received[t]) >= n for t, n in want.items()):
            break
        time.sleep(0.01)
    # A little longer: anything else published in the same batch.
    linger = time.time() + 0.3
    while time.time() < linger:
        take_all()
        time.sleep(0.01)

    result = {
        "matched_after_s": matched_after,
        "late_s": late,
        "sent": len(built),
        "send_lag_max_s": lag_max,
        "received": {t: [to_json(s) for s in v] for t, v in received.items()},
    }
    with open(sys.argv[2], "w") as fh:
        json.dump(result, fh)
    counts = ", ".join(f"{t} {len(v)}" for t, v in received.items())
    log(f"received: {counts}")
    ok = len(received["/symtrack/spectrum_deviation"]) >= want["/symtrack/spectrum_deviation"]
    if not ok:
        log(f"expected at least {want['/symtrack/spectrum_deviation']} deviations")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
