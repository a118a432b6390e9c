#!/usr/bin/env python3
"""Open a rosbag2 bag folder with rosbags' rosbag2 Reader (the metadata.yaml route, as
`ros2 bag info/play DIR` take it) and check it against what the writer says it sent.

    check_rosbag2_folder.py --expect EXPECT.json --msg-dir msg/msg DIR

EXPECT.json is the file scripts/verify_bag.py takes (written by tests/bag_common.rs
write_expect): the messages the folder must hold and each topic's type and offered QoS.

Checks: rosbags.rosbag2.Reader(DIR) opens (metadata.yaml parsed, every listed file present
and opened by rosbags' MCAP storage plugin); each connection's type and parsed QoS equal the
expected ones; every message is deserialised with a typestore of Stores.ROS2_JAZZY plus the
.msg files of --msg-dir, re-serialising gives the recorded bytes (up to 3 trailing zero
padding bytes), and the decoded messages equal EXPECT's, field by field (verify_bag.py's
exact comparison). Prints a JSON report (what rosbags says: version, files, counts per
topic, start/end time) for the Rust test to compare with its own reader; exit status 0 only
if every check passed.
"""

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "scripts"))
import verify_bag  # noqa: E402  (the repository's own bag checks: typestore, compare_all)
from rosbags.rosbag2 import Reader  # noqa: E402
from ruamel.yaml import YAML  # noqa: E402


def check(args, expect):
    ts = verify_bag.typestore(args.msg_dir, args.package)
    folder = Path(args.dir)
    meta = YAML(typ="safe").load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = {}
    got = []
    reencoded = 0
    with Reader(folder) as r:
        for c in r.connections:
            t = expect["topics"].get(c.topic)
            if t is None:
                raise verify_bag.Mismatch(f"unexpected topic {c.topic}")
            if c.msgtype != t["type"]:
                raise verify_bag.Mismatch(f"{c.topic}: type {c.msgtype} != {t['type']}")
            qos = [verify_bag.qos_dict(q) for q in c.ext.offered_qos_profiles]
            if qos != t["qos"]:
                raise verify_bag.Mismatch(f"{c.topic}: QoS {qos} != {t['qos']}")
            if c.ext.serialization_format != "cdr":
                raise verify_bag.Mismatch(f"{c.topic}: format {c.ext.serialization_format}")
            topics[c.topic] = {"type": c.msgtype, "count": c.msgcount}
        for c, t, raw in r.messages():
            msg = ts.deserialize_cdr(raw, c.msgtype)
            if not verify_bag.same_modulo_padding(bytes(ts.serialize_cdr(msg, c.msgtype)), bytes(raw)):
                raise verify_bag.Mismatch(f"{c.topic} @ {t}: re-encoding differs from the recorded bytes")
            reencoded += 1
            got.append({"topic": c.topic, "type": c.msgtype, "log_time": t,
                        "decoded": [("rosbags rosbag2.Reader + msg/ typestore", msg)]})
        report = {
            "version": meta["version"],
            "storage_identifier": meta["storage_identifier"],
            "relative_file_paths": meta["relative_file_paths"],
            "files": [{"path": f["path"], "start": f["starting_time"]["nanoseconds_since_epoch"],
                       "duration": f["duration"]["nanoseconds"], "count": f["message_count"]}
                      for f in meta["files"]],
            "message_count": r.message_count,
            "start_time": r.start_time,
            "end_time": r.end_time,
            "duration": r.duration,
            "topics": topics,
        }
    verify_bag.compare_all(expect["messages"], got, "rosbags rosbag2.Reader")
    report.update({"ok": True, "messages": len(got), "reencoded_equal": reencoded})
    return report


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--expect", required=True)
    ap.add_argument("--msg-dir", required=True, help="directory of symtrack_msgs .msg files")
    ap.add_argument("--package", default="symtrack_msgs")
    ap.add_argument("dir")
    args = ap.parse_args()
    expect = json.loads(Path(args.expect).read_text())
    try:
        report = check(args, expect)
    except Exception as e:  # a reader error is a failed check too: report it as one
        print(json.dumps({"ok": False, "error": f"{type(e).__name__}: {e}"}))
        print(f"MISMATCH: {type(e).__name__}: {e}", file=sys.stderr)
        sys.exit(1)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
