#!/usr/bin/env python3
"""Load and crash test of `symtrack node` with an Eclipse Cyclone DDS publisher, inside a
private network namespace (loopback only: DDS never reaches a real network).

    node_load.py load  --symtrack BIN [--duration 600] [--sensors 8] [--out FILE.json]
    node_load.py crash --symtrack BIN [--runs 20] [--min-s 5] [--max-s 15] [--out FILE.json]

load:  8 sensors x 25.6 kHz in blocks of 256 (800 blocks/s, reliable QoS), a passage every
       10 s; samples the node's RSS and CPU every second; SIGINT at the end; then checks that
       every block sent is in the node's bag exactly once, RSS after warm-up stays within
       10 % of its first value, every passage was evaluated, and reports the latencies.
crash: the same load, `kill -9` at a uniformly random time in [min-s, max-s] per run; the
       unfinished file is recovered with `symtrack bag recover`, opened with the Python mcap
       indexed reader and rosbags; lost blocks must be only the newest ones of each sensor
       (a tail) and cover at most the flush interval (+ the blocks in flight: one flush
       interval of node.recording.flush_interval_s, default 2 s). Reports the worst loss.

The script re-executes itself under `unshare -rn` (or `-n` as root), brings `lo` up with
multicast, and stops every process it starts (the node is killed on every path out).
Needs the pip packages of scripts/requirements-test.txt (cyclonedds, mcap, rosbags).
"""
import argparse
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SETUP = ('ip link set lo up && ip link set lo multicast on && '
         'ip route add 224.0.0.0/4 dev lo && exec "$0" "$@"')
FS_HZ = 25600.0
BLOCK = 256
FLUSH_S = 2.0


def enter_netns():
    if os.environ.get("SYMTRACK_IN_NETNS"):
        return
    for flag in ("-n", "-rn"):
        if subprocess.run(["unshare", flag, "true"], capture_output=True).returncode == 0:
            env = dict(os.environ, SYMTRACK_IN_NETNS="1")
            r = subprocess.run(["unshare", flag, "sh", "-c", SETUP, sys.executable, *sys.argv], env=env)
            sys.exit(r.returncode)
    sys.exit("node_load.py: cannot create a network namespace (unshare -n / -rn)")


def peer_types():
    sys.path.insert(0, str(ROOT / "tests" / "interop"))
    import cyclone_peer as cp  # the IDL types of the interop peer (one definition)
    return cp


class Node:
    """`symtrack node` with stderr collected; killed on close."""

    def __init__(self, binary, rec_dir, sensors, retention_s=60.0, extra=()):
        args = [binary, "node", "--params-file", str(ROOT / "config/site.yaml"),
                "--set", "node.qos.sensor_data.reliability=reliable",
                "--set", "node.qos.sensor_data.depth=1000",
                "--set", "node.sensors=[%s]" % ", ".join(sensors),
                "--set", "node.pipeline.finalize_delay_s=0.5",
                "--set", f"node.pipeline.retention_s={retention_s}",
                "--set", f"node.recording.flush_interval_s={FLUSH_S}",
                "--record-dir", str(rec_dir), *extra]
        env = {k: v for k, v in os.environ.items()
               if k not in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_LOCALHOST_ONLY")}
        self.p = subprocess.Popen(args, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=env)
        self.lines = []
        self.ready = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self):
        for line in self.p.stderr:
            self.lines.append(line.rstrip("\n"))
            if ": ready (" in line:
                self.ready.set()

    def sample(self):
        """(rss bytes, cpu seconds) from /proc."""
        try:
            st = Path(f"/proc/{self.p.pid}/stat").read_text().rsplit(")", 1)[1].split()
            tck = os.sysconf("SC_CLK_TCK")
            cpu = (int(st[11]) + int(st[12])) / tck
            rss = int(st[21]) * os.sysconf("SC_PAGE_SIZE")
            return rss, cpu
        except (OSError, IndexError):
            return None

    def close(self):
        if self.p.poll() is None:
            self.p.kill()
        self.p.wait()


def publish(cp, sensors, duration_s, stop_at=None, node=None, samples=None, kill=None, started=None):
    """Publishes the load; returns (sent blocks per sensor, passages sent, …). With `kill`
    (a dict the killer thread sets "t" in), the blocks written before the kill are stored in
    kill["seq"]."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration
    os.environ.setdefault("CYCLONEDDS_URI", "file://" + str(ROOT / "tests/interop/cyclone_lo.xml"))
    dp = DomainParticipant(0)
    rel = Policy.Reliability.Reliable(duration(milliseconds=500))
    w_acc = DataWriter(dp, Topic(dp, "rt/symtrack/acceleration", cp.AccelerationBlock_),
                       qos=Qos(rel, Policy.History.KeepLast(2000)))
    w_pas = DataWriter(dp, Topic(dp, "rt/symtrack/train_passage", cp.TrainPassage_),
                       qos=Qos(rel, Policy.History.KeepLast(10)))
    t_end = time.time() + 30
    while time.time() < t_end and (len(w_acc.get_matched_subscriptions()) == 0
                                   or len(w_pas.get_matched_subscriptions()) == 0):
        time.sleep(0.05)
    if not w_acc.get_matched_subscriptions():
        raise SystemExit("no subscriber matched the acceleration writer within 30 s")
    time.sleep(0.5)
    import math
    rng = random.Random(1)
    noise = [float(rng.gauss(0.0, 0.05)) for _ in range(BLOCK * 16)]
    seq = {s: 0 for s in sensors}
    if started is not None:
        started.set()
    t0 = time.time()
    t0_ns = time.time_ns()
    period = BLOCK / FS_HZ
    passages = 0
    next_passage = 10.0
    k = 0
    next_sample = 0.0
    while True:
        el = time.time() - t0
        if kill is not None and "t" in kill and "seq" not in kill:
            kill["seq"] = dict(seq)
            stop_at = el + 0.5
        if el >= duration_s or (stop_at is not None and el >= stop_at):
            break
        due = int(el / period)
        while k <= due:
            stamp = t0_ns + int(k * period * 1e9)
            for s in sensors:
                o = (seq[s] * BLOCK) % (len(noise) - BLOCK)
                w_acc.write(cp.AccelerationBlock_(
                    header=cp.Header_(stamp=cp.Time_(sec=stamp // 10**9, nanosec=stamp % 10**9), frame_id=s),
                    sensor_id=s, axis=2, sample_rate_hz=FS_HZ, sequence=seq[s], full_scale_mps2=0.0,
                    samples_mps2=noise[o:o + BLOCK]))
                seq[s] += 1
            k += 1
        if el >= next_passage:
            start = t0_ns + int((next_passage - 6.0) * 1e9)
            end = t0_ns + int((next_passage - 1.0) * 1e9)
            passages += 1
            w_pas.write(cp.TrainPassage_(
                header=cp.Header_(stamp=cp.Time_(sec=end // 10**9, nanosec=end % 10**9), frame_id="track"),
                passage_id=f"load-{passages:04d}", train_id="L", vehicle_type="paper", speed_mps=18.0,
                direction=1, passage_start=cp.Time_(sec=start // 10**9, nanosec=start % 10**9),
                passage_end=cp.Time_(sec=end // 10**9, nanosec=end % 10**9), axle_loads_n=[]))
            next_passage += 10.0
        if node is not None and samples is not None and el >= next_sample:
            s = node.sample()
            if s:
                samples.append((el, *s))
            next_sample += 1.0
        time.sleep(min(period / 2, 0.005))
    lag = time.time() - t0 - duration_s if stop_at is None else 0.0
    time.sleep(1.0 if stop_at is None else 0.0)  # let reliable writers deliver the tail
    return seq, passages, dp, (w_acc, w_pas), lag


def bag_blocks(paths):
    """{sensor: sorted sequences} of AccelerationBlock messages, read with the mcap indexed
    reader (summary, chunk indexes, CRCs)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out = {}
    for p in paths:
        with open(p, "rb") as f:
            r = make_reader(f, decoder_factories=[DecoderFactory()], validate_crcs=True)
            summ = r.get_summary()
            assert summ is not None and summ.statistics is not None, f"{p}: no summary/statistics"
            assert summ.chunk_indexes, f"{p}: no chunk indexes"
            for _, ch, msg, dec in r.iter_decoded_messages(topics=["/symtrack/acceleration"]):
                out.setdefault(dec.sensor_id, []).append(dec.sequence)
    return {k: sorted(v) for k, v in out.items()}


def rosbags_count(paths):
    from rosbags.highlevel import AnyReader
    n = 0
    with AnyReader([Path(p) for p in paths]) as r:
        for _ in r.messages(connections=[c for c in r.connections if c.topic == "/symtrack/acceleration"]):
            n += 1
    return n


def run_load(a):
    work = Path(tempfile.mkdtemp(prefix="symtrack-load-"))
    try:
        return run_load_in(a, work)
    finally:
        subprocess.run(["rm", "-rf", str(work)])


def run_load_in(a, work):
    cp = peer_types()
    sensors = [f"s{i}" for i in range(1, a.sensors + 1)]
    node = Node(a.symtrack, work / "rec", sensors, a.retention_s)
    try:
        assert node.ready.wait(60), "node not ready:\n" + "\n".join(node.lines)
        samples = []
        seq, passages, dp, ws, lag = publish(cp, sensors, a.duration, node=node, samples=samples)
        time.sleep(2.0)  # last passage's finalize delay
        node.p.send_signal(signal.SIGINT)
        node.p.wait(60)
        del ws, dp
    finally:
        node.close()
    files = sorted((work / "rec").rglob("*.mcap"))  # in the run's rosbag2 folder
    got = bag_blocks(files)
    missing = {s: seq[s] - len(set(got.get(s, []))) for s in sensors}
    dups = {s: len(got.get(s, [])) - len(set(got.get(s, []))) for s in sensors}
    # After warm-up: the block buffer fills for retention_s, the first passage adds its spectra.
    warm = [x for x in samples if x[0] >= a.retention_s + 6.0]
    rss0, rss1 = (warm[0][1], warm[-1][1]) if warm else (0, 0)
    rss_max = max((x[1] for x in warm), default=0)
    cpu = (samples[-1][2] - samples[0][2]) / (samples[-1][0] - samples[0][0]) if len(samples) > 1 else float("nan")
    summary = [l for l in node.lines if "passages evaluated" in l or "beyond track" in l or "queues:" in l]
    evaluated = None
    for l in node.lines:
        if "passages evaluated" in l:
            evaluated = int(l.split(" passages evaluated")[0].rsplit(" ", 1)[1])
    res = {
        "duration_s": a.duration, "retention_s": a.retention_s, "sensors": len(sensors), "blocks_sent": sum(seq.values()),
        "blocks_missing": sum(missing.values()), "blocks_duplicated": sum(dups.values()),
        "rosbags_blocks": rosbags_count(files), "files": len(files),
        "rss_first_mib": rss0 / 2**20, "rss_last_mib": rss1 / 2**20, "rss_max_mib": rss_max / 2**20,
        "rss_growth": (rss_max - rss0) / rss0 if rss0 else None,
        "cpu_fraction_of_one_core": cpu, "passages_sent": passages, "passages_evaluated": evaluated,
        "publisher_lag_s": lag, "node_summary": summary, "uptime": os.getloadavg(),
    }
    print(json.dumps(res, indent=1))
    ok = (res["blocks_missing"] == 0 and res["blocks_duplicated"] == 0
          and res["rosbags_blocks"] == res["blocks_sent"] and res["rss_growth"] is not None
          and res["rss_growth"] <= 0.10 and evaluated == passages)
    if a.out:
        Path(a.out).write_text(json.dumps(res, indent=1))
    return 0 if ok else 1


def run_crash(a):
    cp = peer_types()
    sensors = [f"s{i}" for i in range(1, a.sensors + 1)]
    rng = random.Random(a.seed)
    runs = []
    for i in range(a.runs):
        work = Path(tempfile.mkdtemp(prefix="symtrack-crash-"))
        at = rng.uniform(a.min_s, a.max_s)
        node = Node(a.symtrack, work / "rec", sensors)
        try:
            assert node.ready.wait(60), "node not ready"
            holder = {}
            started = threading.Event()

            def killer():
                started.wait(60)
                time.sleep(at)
                node.p.send_signal(signal.SIGKILL)
                holder["t"] = time.time()
            # `at` counts from the first block; publish until slightly after the kill.
            th = threading.Thread(target=killer)
            th.start()
            seq, _, dp, ws, _ = publish(cp, sensors, a.max_s + 5, stop_at=None, kill=holder, started=started)
            th.join()
            node.p.wait(10)
            del ws, dp
        finally:
            node.close()
        raw = sorted((work / "rec").rglob("*.mcap"))  # in the run's rosbag2 folder
        rec = work / "recovered"
        rec.mkdir()
        outs = []
        for f in raw:
            o = rec / f.name
            r = subprocess.run([a.symtrack, "bag", "recover", str(f), str(o)], capture_output=True, text=True)
            if r.returncode != 0 or not o.exists():
                runs.append({"run": i, "kill_s": at, "error": f"recover failed: {r.stderr.strip()}"})
                break
            outs.append(o)
        else:
            got = bag_blocks(outs)
            nrb = rosbags_count(outs)
            # Loss = blocks written by the publisher before the kill - blocks recorded (an upper
            # bound: blocks still in flight in DDS at the kill count as lost); tail-only: the
            # recorded sequences of each sensor are 0..n-1 without holes.
            sent_before_kill = holder["seq"]
            holes = sum(1 for s in sensors for a_, b_ in zip(got.get(s, []), got.get(s, [])[1:]) if b_ != a_ + 1)
            starts_at_zero = all(got.get(s, [0])[0] == 0 for s in sensors if got.get(s))
            lost = [max(0, sent_before_kill[s] - len(got.get(s, []))) for s in sensors]
            runs.append({"run": i, "kill_s": round(at, 3), "recorded_blocks": sum(len(v) for v in got.values()),
                         "rosbags_blocks": nrb, "lost_blocks_max_per_sensor": max(lost),
                         "lost_s": max(lost) * BLOCK / FS_HZ, "lost_blocks_total": sum(lost),
                         "holes": holes, "prefix_from_zero": starts_at_zero})
        print(json.dumps(runs[-1]), flush=True)
        subprocess.run(["rm", "-rf", str(work)])
    good = [r for r in runs if "error" not in r]
    worst = max(good, key=lambda r: r["lost_s"]) if good else None
    res = {"runs": len(runs), "recovered": len(good), "worst_loss_s": worst and worst["lost_s"],
           "worst_loss_blocks_total": worst and worst["lost_blocks_total"], "flush_interval_s": FLUSH_S,
           "all_tail_only": all(r["holes"] == 0 and r["prefix_from_zero"] for r in good),
           "all_opened_in_rosbags": all(r["rosbags_blocks"] == r["recorded_blocks"] for r in good),
           "details": runs, "uptime": os.getloadavg()}
    print(json.dumps({k: v for k, v in res.items() if k != "details"}, indent=1))
    if a.out:
        Path(a.out).write_text(json.dumps(res, indent=1))
    ok = (len(good) == len(runs) and res["all_tail_only"] and res["all_opened_in_rosbags"]
          and worst is not None and worst["lost_s"] <= FLUSH_S + 0.5)
    return 0 if ok else 1


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mode", choices=["load", "crash"])
    ap.add_argument("--symtrack", required=True)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--sensors", type=int, default=8)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--min-s", type=float, default=5.0)
    ap.add_argument("--max-s", type=float, default=15.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--retention-s", type=float, default=60.0,
                    help="node.pipeline.retention_s (RSS is compared after retention + 6 s)")
    ap.add_argument("--out")
    a = ap.parse_args()
    a.symtrack = str(Path(a.symtrack).resolve())
    enter_netns()
    sys.exit(run_load(a) if a.mode == "load" else run_crash(a))


if __name__ == "__main__":
    main()
