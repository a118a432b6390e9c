#!/usr/bin/env python3
"""Write a ROS 2 bag with the Python `rosbags` writer (an independent implementation of
rosbag2's MCAP storage), using the symtrack_msgs definitions from msg/msg/*.msg and the
standard interfaces of rosbags' Jazzy typestore, and dump what was written as JSON.

    write_rosbags_bag.py BAG_DIR EXPECT.json [--msg-dir msg/msg] [--count N] [--zstd]

BAG_DIR must not exist (rosbags creates BAG_DIR/metadata.yaml and BAG_DIR/BAG_DIR.mcap).
EXPECT.json: {"messages": [{"topic", "type", "log_time", "msg": {...}}], "topics": {topic:
{"type", "qos": [...]}}}. Floating-point values are written as strings "f64:<repr>" (float32
values widened to float64 first), so that the reader under test can parse them correctly
rounded and compare exactly: serde_json without its float_roundtrip feature may parse a decimal
float 1 ulp off.
"""

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_types_from_msg, get_typestore


def plain(v):
    if dataclasses.is_dataclass(v):
        return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)
                if not str(f.type).startswith(("ClassVar", "typing.ClassVar"))}
    if isinstance(v, np.ndarray):
        return plain(v.tolist())
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, np.generic):
        return plain(v.item())
    if isinstance(v, float):
        return f"f64:{v!r}"
    return v


def qos_dict(q):
    return {
        "history": q.history.value, "depth": q.depth, "reliability": q.reliability.value,
        "durability": q.durability.value, "deadline": {"sec": q.deadline.sec, "nsec": q.deadline.nsec},
        "lifespan": {"sec": q.lifespan.sec, "nsec": q.lifespan.nsec}, "liveliness": q.liveliness.value,
        "liveliness_lease_duration": {"sec": q.liveliness_lease_duration.sec, "nsec": q.liveliness_lease_duration.nsec},
        "avoid_ros_namespace_conventions": q.avoid_ros_namespace_conventions,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("bag_dir")
    ap.add_argument("expect")
    ap.add_argument("--msg-dir", default=str(Path(__file__).resolve().parent.parent / "msg" / "msg"))
    ap.add_argument("--count", type=int, default=5)
    ap.add_argument("--zstd", action="store_true", help="zstd-compress chunks (CompressionMode.STORAGE)")
    args = ap.parse_args()

    ts = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for f in sorted(Path(args.msg_dir).glob("*.msg")):
        types.update(get_types_from_msg(f.read_text(), f"symtrack_msgs/msg/{f.stem}"))
    ts.register(types)
    T = ts.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Acc, Passage, Track = T["symtrack_msgs/msg/AccelerationBlock"], T["symtrack_msgs/msg/TrainPassage"], T["symtrack_msgs/msg/TrackState"]
    Bands, Dev = T["symtrack_msgs/msg/PsdBands"], T["symtrack_msgs/msg/SpectrumDeviation"]
    Imu, Quat, Vec3 = T["sensor_msgs/msg/Imu"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Vector3"]
    DiagArray, DiagStatus, KeyValue = (T[f"diagnostic_msgs/msg/{n}"] for n in ("DiagnosticArray", "DiagnosticStatus", "KeyValue"))

    inf = QosTime(9223372036, 854775807)
    sensor = Qos(QosHistory.KEEP_LAST, 5, QosReliability.BEST_EFFORT, QosDurability.VOLATILE, inf, inf,
                 QosLiveliness.AUTOMATIC, inf, False)
    reliable = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE, inf, inf,
                   QosLiveliness.AUTOMATIC, inf, False)
    latched = Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL, inf, inf,
                  QosLiveliness.AUTOMATIC, inf, False)

    topics = {
        "/rosbags/acceleration": (Acc, sensor),
        "/rosbags/imu": (Imu, sensor),
        "/rosbags/passage": (Passage, reliable),
        "/rosbags/track_state": (Track, latched),
        "/rosbags/psd_bands": (Bands, reliable),
        "/rosbags/deviation": (Dev, reliable),
        "/diagnostics": (DiagArray, reliable),
    }

    def hdr(t, frame):
        return Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id=frame)

    def make(cls, i, t):
        f64 = lambda n, a, b: np.array([a + b * k for k in range(n)], dtype=np.float64)
        if cls is Acc:
            return Acc(header=hdr(t, "rosbags_acc"), sensor_id=f"acc-{i:02d}", axis=Acc.AXIS_Y,
                       sample_rate_hz=12800.0 + i / 7, sequence=2**64 - 1 - i, full_scale_mps2=np.float32(0.1),
                       samples_mps2=(np.arange(16 + i, dtype=np.float32) * np.float32(0.3) - np.float32(i)))
        if cls is Imu:
            return Imu(header=hdr(t, "imu"), orientation=Quat(x=0.0, y=0.0, z=np.sin(i / 10), w=np.cos(i / 10)),
                       orientation_covariance=f64(9, -1.0, 0.0),
                       angular_velocity=Vec3(x=0.01 * i, y=-0.02, z=1 / 3),
                       angular_velocity_covariance=f64(9, 0.0, 1e-4),
                       linear_acceleration=Vec3(x=0.1 * i, y=0.2, z=-9.81),
                       linear_acceleration_covariance=f64(9, 0.5, -0.05))
        if cls is Passage:
            return Passage(header=hdr(t, ""), passage_id=f"R{i}", train_id="ICE 1001" if i % 2 else "",
                           vehicle_type="metro_b", speed_mps=33.3 + i, direction=Passage.DIRECTION_UP,
                           passage_start=Time(sec=1_700_000_000 + i, nanosec=5), passage_end=Time(sec=1_700_000_009 + i, nanosec=999_999_999),
                           axle_loads_n=f64(i % 3 * 4, 1.2e5, 0.1))
        if cls is Track:
            return Track(header=hdr(t, "S7"), section_id="S7", pad_temperature_c=21.5 - i * 0.3,
                         generator_installed=bool(i % 2), irregularity_class="german_low")
        n = 2 + i
        if cls is Bands:
            c = f64(n, 12.5, 3.1)
            return Bands(header=hdr(t, ""), passage_id=f"R{i}", channel="acc-00", band_centre_hz=c,
                         band_lower_hz=c * 0.89, band_upper_hz=c * 1.12, predicted_psd=f64(n, 1e-4, 1e-5),
                         lower_psd=f64(n, 0.5e-4, 1e-5), upper_psd=f64(n, 2e-4, 1e-5),
                         measured_psd=f64(n, 1.2e-4, 1e-5))
        if cls is Dev:
            c = f64(n, 12.5, 3.1)
            return Dev(header=hdr(t, ""), passage_id=f"R{i}", sensor_id="acc-00", band_centre_hz=c,
                       band_lower_hz=c * 0.89, band_upper_hz=c * 1.12, measured_psd=f64(n, 1.1e-4, 1e-5),
                       predicted_psd=f64(n, 1e-4, 1e-5), ratio_db=f64(n, 0.41, 0.2), lower_bound_db=f64(n, -2.9, 0.0),
                       upper_bound_db=f64(n, 3.3, 0.0), flag=np.array([k % 5 for k in range(n)], dtype=np.uint8),
                       severity=np.array([k % 3 for k in range(n)], dtype=np.uint8), n_tested=n, n_flagged=i % 2,
                       verdict=Dev.SEVERITY_ERROR if i % 2 else Dev.SEVERITY_OK)
        if cls is DiagArray:
            return DiagArray(header=hdr(t, ""), status=[
                DiagStatus(level=k % 4, name=f"rosbags: part {k}", message="ok" if k == 0 else "check",
                           hardware_id="", values=[KeyValue(key="i", value=str(i)), KeyValue(key="k", value=str(k))])
                for k in range(i % 3)])
        raise AssertionError(cls)

    out = Path(args.bag_dir)
    messages = []
    writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
    if args.zstd:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer as w:
        conns = {topic: w.add_connection(topic, cls.__msgtype__, typestore=ts, offered_qos_profiles=[q])
                 for topic, (cls, q) in topics.items()}
        t0 = 1_700_000_000_000_000_000
        for i in range(args.count):
            for j, (topic, (cls, q)) in enumerate(topics.items()):
                # Topics interleave; log times strictly increasing overall.
                t = t0 + i * 100_000_000 + j * 1_000_000
                msg = make(cls, i, t)
                w.write(conns[topic], t, ts.serialize_cdr(msg, cls.__msgtype__))
                messages.append({"topic": topic, "type": cls.__msgtype__, "log_time": t, "msg": plain(msg)})
    expect = {"messages": messages,
              "topics": {t: {"type": cls.__msgtype__, "qos": [qos_dict(q)]} for t, (cls, q) in topics.items()}}
    Path(args.expect).write_text(json.dumps(expect, indent=1))
    print(json.dumps({"ok": True, "messages": len(messages), "files": sorted(p.name for p in out.iterdir())}))


if __name__ == "__main__":
    main()
