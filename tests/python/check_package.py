"""Checks of the Python package `symtrack` (python/) against the command line and against an
independent MCAP decoder. Run by tests/python_package.rs:

    check_package.py SYMTRACK_EXE REPO_DIR WORK_DIR

Exits non-zero with one line per failed check.
"""

import json
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import symtrack

exe, repo, work = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
paper = repo / "config" / "paper.yaml"
failures = []


def cli(*args):
    r = subprocess.run([exe, *args], capture_output=True, text=True, cwd=repo)
    if r.returncode != 0:
        raise SystemExit(f"symtrack {' '.join(args)} failed: {r.stderr.strip()}")
    return r.stdout


def same(py, ref, at):
    """The same keys (in any order), and every number bit for bit (py arrays vs the JSON's lists)."""
    if isinstance(ref, dict):
        if not isinstance(py, dict) or sorted(py) != sorted(ref):
            failures.append(f"{at}: keys {sorted(py) if isinstance(py, dict) else type(py)} != {sorted(ref)}")
            return
        for k in ref:
            same(py[k], ref[k], f"{at}.{k}")
    elif isinstance(ref, list) and ref and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in ref):
        if not isinstance(py, np.ndarray):
            failures.append(f"{at}: {type(py).__name__}, not a NumPy array")
            return
        want = np.asarray(ref, dtype=py.dtype)
        if py.dtype == np.float64:
            equal = np.array_equal(py.view(np.uint64), want.view(np.uint64))
        else:
            equal = np.array_equal(py, want)
        if not equal or py.shape != want.shape:
            failures.append(f"{at}: array differs from the CLI's JSON")
    elif isinstance(ref, list):
        if isinstance(py, np.ndarray):  # a rectangular list of number lists
            same(list(py), ref, at) if py.ndim == 2 else failures.append(f"{at}: ndim {py.ndim}")
            return
        if not isinstance(py, list) or len(py) != len(ref):
            failures.append(f"{at}: list of {len(ref)} expected")
            return
        for i, (a, b) in enumerate(zip(py, ref)):
            same(a, b, f"{at}[{i}]")
    elif isinstance(ref, float):
        if not (isinstance(py, float) and np.float64(py).view(np.uint64) == np.float64(ref).view(np.uint64)):
            failures.append(f"{at}: {py!r} != {ref!r}")
    elif py != ref:
        failures.append(f"{at}: {py!r} != {ref!r}")


# 1. predict() on the paper file = `predict --json`, bit for bit.
same(symtrack.predict(paper), json.loads(cli("predict", "--params", str(paper), "--json")), "predict")

# 2. a dict of the file's structure with overrides = the file with --set.
from ruamel.yaml import YAML

params = YAML(typ="safe").load(paper.read_text())
py = symtrack.predict(params, set={"vehicle.speed_mps": 12.5, "track.generator.enabled": False},
                      base_dir=paper.parent)
ref = json.loads(cli("predict", "--params", str(paper), "--set", "vehicle.speed_mps=12.5",
                     "--set", "track.generator.enabled=false", "--json"))
same(py, ref, "predict(dict, set)")
if py["speed_mps"] != 12.5 or py["generator"] is not False:
    failures.append("predict(dict, set): overrides not applied")

# 3. bad input: SymtrackError (a ValueError) with one line naming the key.
try:
    symtrack.predict(paper, set={"vehicle.speed_mps": -3})
    failures.append("a negative speed was accepted")
except symtrack.SymtrackError as e:
    msg = str(e)
    if "speed_mps" not in msg or "\n" in msg:
        failures.append(f"error message not one line naming the key: {msg!r}")
try:
    symtrack.read_bag(work / "missing.mcap")
    failures.append("a missing bag was accepted")
except symtrack.SymtrackError:
    pass

# 4. read_bag() against the mcap + mcap-ros2-support decoder (shares no code with the Rust
#    reader), on the monitor's outputs of a replayed bag.
out = work / "replayed.mcap"
cli("replay", str(repo / "bags" / "demo.mcap"), "--params", str(paper), "--out", str(out))
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory


def plain(m):
    """The decoded message as JSON-like values: NaN as None (as serde writes it), byte
    arrays as lists of integers."""
    if hasattr(m, "__slots__"):
        return {k: plain(getattr(m, k)) for k in m.__slots__}
    if isinstance(m, (bytes, bytearray)):
        return list(m)
    if isinstance(m, (list, tuple)):
        return [plain(x) for x in m]
    if isinstance(m, float) and m != m:
        return None
    return m


with warnings.catch_warnings():
    warnings.simplefilter("error")  # an undamaged bag warns about nothing
    ours = symtrack.read_bag(out)
with open(out, "rb") as f:
    theirs = list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(log_time_order=True))
if len(ours) != len(theirs):
    failures.append(f"read_bag: {len(ours)} messages, the mcap reader {len(theirs)}")
topics = set()
for i, (a, (schema, channel, message, decoded)) in enumerate(zip(ours, theirs)):
    topics.add(a["topic"])
    if (a["topic"], a["log_time_ns"], a["publish_time_ns"]) != (channel.topic, message.log_time, message.publish_time):
        failures.append(f"read_bag[{i}]: topic/times differ")
        break
    if a["type"].replace("/msg/", "/") != schema.name.replace("/msg/", "/"):
        failures.append(f"read_bag[{i}]: type {a['type']} != {schema.name}")
        break
    ref = plain(decoded)
    n = len(failures)
    same(a["message"], ref, f"read_bag[{i}] {a['topic']}")
    if len(failures) > n:
        break
derived = {t for t in topics if t.startswith("/symtrack/")}
if not derived:
    failures.append(f"read_bag: no monitor outputs among {sorted(topics)}")
only = symtrack.read_bag(out, topics=sorted(derived)[0])
if not only or any(m["topic"] != sorted(derived)[0] for m in only):
    failures.append("read_bag(topics=...) did not filter")


def cli_full(*args):
    """(stdout, the `warning: ` lines of stderr without the prefix) of a successful run."""
    r = subprocess.run([exe, *args], capture_output=True, text=True, cwd=repo)
    if r.returncode != 0:
        raise SystemExit(f"symtrack {' '.join(args)} failed: {r.stderr.strip()}")
    return r.stdout, [l[len("warning: "):] for l in r.stderr.splitlines() if l.startswith("warning: ")]


def expect_error(what, fn, needle):
    """fn() raises SymtrackError with one line containing needle."""
    try:
        fn()
        failures.append(f"{what}: accepted")
    except symtrack.SymtrackError as e:
        if needle not in str(e) or "\n" in str(e):
            failures.append(f"{what}: message {str(e)!r} lacks {needle!r} or is not one line")


# 5. modes() = `modes --json`, with an override as --generator does it.
same(symtrack.modes(paper), json.loads(cli("modes", "--params", str(paper), "--json")), "modes")
same(symtrack.modes(paper, set={"track.generator.enabled": False}),
     json.loads(cli("modes", "--params", str(paper), "--generator", "off", "--json")), "modes(off)")

# 6. wayside() = `predict --wayside SENSOR --json` (the site file's mid-span sensor, a coarse grid).
site = repo / "config" / "site.yaml"
fast = {"analysis.fmin_hz": 5, "analysis.points": 600, "analysis.spacing": "log"}
fast_args = [a for k, v in fast.items() for a in ("--set", f"{k}={v}")]
same(symtrack.wayside(site, "rail_z_1", set=fast),
     json.loads(cli("predict", "--params", str(site), *fast_args, "--wayside", "rail_z_1", "--json")),
     "wayside")
expect_error("wayside(unknown sensor)", lambda: symtrack.wayside(site, "nope", set=fast),
             "--wayside nope: no such sensor in wayside.sensors (configured: ")

# 7. check() = `check --json`: a synthetic fault passage, and a CSV record with an interval.
same(symtrack.check(paper, synthetic="pad-softening", seed=3, speed_mps=20, pad_factor=0.5),
     json.loads(cli("check", "--params", str(paper), "--synthetic", "pad-softening", "--seed", "3",
                    "--speed-mps", "20", "--pad-factor", "0.5", "--json")),
     "check(synthetic)")
record = work / "record.csv"
rng = np.random.default_rng(7)
fs = 2048.0
with open(record, "w") as f:
    f.write("time_s,accel_mps2\n")
    for i, x in enumerate(rng.normal(0.0, 0.5, int(12 * fs))):
        f.write(f"{i / fs!r},{float(x)!r}\n")
same(symtrack.check(paper, record=record, passage_s=(1, 11)),
     json.loads(cli("check", "--params", str(paper), "--record", str(record), "--passage-s", "1.0:11.0",
                    "--json")),
     "check(record)")
expect_error("check(unknown preset)", lambda: symtrack.check(paper, synthetic="pad-soft"),
             "--synthetic pad-soft: unknown preset; allowed: healthy")
expect_error("check(short)", lambda: symtrack.check(paper, synthetic="healthy", duration_s=0.5),
             "--duration-s 0.5: the passage interval holds 2560 samples")
expect_error("check(pad factor)", lambda: symtrack.check(paper, synthetic="healthy", pad_factor=0.5),
             "--pad-factor only applies to --synthetic pad-softening or pad-hardening")
expect_error("check(seed)", lambda: symtrack.check(paper, synthetic="healthy", seed=-3),
             "--seed -3: must be an integer")
expect_error("check(passage)", lambda: symtrack.check(paper, record=record, passage_s=(5, 99)),
             "--passage-s 5.0:99.0: need 0 ≤ START < END ≤ 12")

# 8. replay() = `replay --report`, and its warnings = the CLI's warning lines; a bag cut short
#    gives the damage warnings as SymtrackWarning and the same report.
demo = repo / "bags" / "demo.mcap"
cut = work / "cut.mcap"
cut.write_bytes(demo.read_bytes()[: demo.stat().st_size * 6 // 10])
for name, bag in (("replay", demo), ("replay(cut)", cut)):
    report = work / f"{name}.json"
    _, cli_warnings = cli_full("replay", str(bag), "--params", str(paper), "--report", str(report))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        py = symtrack.replay(bag, paper)
    same(py, json.loads(report.read_text()), name)
    got = [str(w.message) for w in caught if issubclass(w.category, symtrack.SymtrackWarning)]
    if got != cli_warnings:
        failures.append(f"{name}: warnings {got} != the CLI's {cli_warnings}")
    if name == "replay(cut)" and not any("damaged input" in w for w in got):
        failures.append(f"{name}: no damage warning among {got}")
expect_error("replay(missing)", lambda: symtrack.replay(work / "missing.mcap", paper), "does not exist")

if failures:
    print("\n".join(failures))
    sys.exit(1)
print(f"ok: predict x2, modes x2, wayside, check x2, replay x2, errors, read_bag {len(ours)} messages on {len(topics)} topics")
