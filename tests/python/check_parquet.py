"""Checks the fleet tables of `symtrack replay --parquet` against its JSON report.

Usage: check_parquet.py RUNS_DIR

Every sub-folder of RUNS_DIR is one replay: `report.json` (from `--report`) and
`passages.parquet`, `bands.parquet` (from `--parquet` into the same folder). For each
folder the tables are read with pyarrow and every cell is compared with the report:
strings, integers and booleans equal; floats equal exactly (`==`), since both files are
written from the same f64 (the JSON by serde_json's shortest round-trip formatting, which
Python parses back to the same double; Parquet stores the IEEE bits). Nulls stand where
the report has null. Row counts, the schema version in the file metadata and the unit of
every physical column (Arrow field metadata `unit`) are checked against the table below,
written here independently of the Rust writer.

Then one DuckDB query over all folders at once (`read_parquet('RUNS_DIR/*/…')`, joined on
sources and passage id) counts bands and flagged bands per (replay, passage, sensor) and
takes the extreme ratios; each is compared with the report (the counts with the monitor's
own `n_flagged`, the extremes exactly), and DuckDB's reading of the timestamp columns with
the ns columns. Prints one line per check group; exits non-zero on the first mismatch.
"""

import json
import math
import pathlib
import sys

import duckdb
import pyarrow.parquet as pq

PSD = "(m/s^2)^2/Hz"
# Column → unit; columns without a unit (text, counts, flags, dimensionless EDOF) carry none.
UNITS = {
    "passages": {
        "speed_mps": "m/s",
        "start_ns": "ns",
        "end_ns": "ns",
        "evaluated_at_ns": "ns",
        "pad_temperature_c": "degC",
    },
    "bands": {
        "start_ns": "ns",
        "band_centre_hz": "Hz",
        "band_lower_hz": "Hz",
        "band_upper_hz": "Hz",
        "measured_psd": PSD,
        "predicted_psd": PSD,
        "ratio_db": "dB",
        "lower_db": "dB",
        "upper_db": "dB",
        "excess_db": "dB",
    },
}
SCHEMAS = {"passages": "symtrack.passages/1", "bands": "symtrack.bands/1"}
DIRECTIONS = {0: "unknown", 1: "up", 2: "down"}


def fail(msg):
    print(f"FAIL: {msg}")
    sys.exit(1)


def same(a, b, where):
    """Exact equality, with the type kept (a float 1.0 is not the int 1, NaN never equal)."""
    if a is None or b is None:
        ok = a is None and b is None
    elif isinstance(b, float) or isinstance(a, float):
        ok = isinstance(a, float) and isinstance(b, float) and a == b
    else:
        ok = a == b
    if not ok:
        fail(f"{where}: parquet {a!r} != report {b!r}")


def expected_passages(report):
    rows = []
    for p in report["passages"]:
        rows.append(
            {
                "sources": report["inputs"],
                "passage_id": p["passage_id"],
                "train_id": p["train_id"],
                "speed_mps": p["speed_mps"],
                "direction": DIRECTIONS[p["direction"]],
                "start_ns": p["start_ns"],
                "end_ns": p["end_ns"],
                "evaluated_at_ns": p["evaluated_at_ns"],
                "generator": p["track"]["generator"],
                "pad_temperature_c": p["track"]["pad_temperature_c"],
                "irregularity_class": p["track"]["irregularity_class"],
                "verdict": p["verdict"],
                "n_sensors": len(p["sensors"]),
                "n_tested": p["report"]["n_tested"],
                "n_flagged": p["report"]["n_flagged"],
                "missing_sensors": p["missing_sensors"],
            }
        )
    return rows


def expected_bands(report):
    rows = []
    for p in report["passages"]:
        for s in p["sensors"]:
            (channel,) = [c for c in p["report"]["channels"] if c["channel"] == s["sensor_id"]]
            n = len(s["band_centre_hz"])
            if len(channel["bands"]) != n:
                fail(f"{p['passage_id']}/{s['sensor_id']}: report has {len(channel['bands'])} verdicts for {n} bands")
            for i, d in enumerate(channel["bands"]):
                # The sensor's arrays and the report's band verdicts describe the same band.
                same(d["band"]["center_hz"], s["band_centre_hz"][i], "report band centre")
                same(d["measured_psd"], s["measured_psd"][i], "report measured psd")
                rows.append(
                    {
                        "sources": report["inputs"],
                        "passage_id": p["passage_id"],
                        "start_ns": p["start_ns"],
                        "sensor_id": s["sensor_id"],
                        "band_index": d["band"]["index"],
                        "band_label": s["band_label"][i],
                        "band_centre_hz": s["band_centre_hz"][i],
                        "band_lower_hz": s["band_lower_hz"][i],
                        "band_upper_hz": s["band_upper_hz"][i],
                        "measured_psd": s["measured_psd"][i],
                        "predicted_psd": s["predicted_psd"][i],
                        "ratio_db": s["ratio_db"][i],
                        "lower_db": d["lower_db"],
                        "upper_db": d["upper_db"],
                        "edof": d["edof"],
                        "flag": s["flag"][i],
                        "excluded_reason": d["excluded_reason"],
                        "severity": s["severity"][i],
                        "excess_db": d["excess_db"],
                    }
                )
    return rows


def check_table(folder, name, expected):
    path = folder / f"{name}.parquet"
    meta = pq.read_metadata(path)
    kv = meta.metadata or {}
    same(kv.get(b"symtrack.schema", b"").decode(), SCHEMAS[name], f"{path}: file metadata schema")
    table = pq.read_table(path)
    same((table.schema.metadata or {}).get(b"symtrack.schema", b"").decode(), SCHEMAS[name], f"{path}: arrow schema metadata")
    for field in table.schema:
        fm = field.metadata or {}
        unit = fm.get(b"unit", b"").decode() or None
        same(unit, UNITS[name].get(field.name), f"{path}: unit of {field.name}")
        if not fm.get(b"description"):
            fail(f"{path}: {field.name} has no description")
    same(table.num_rows, len(expected), f"{path}: rows")
    if name == "passages" or name == "bands":
        for col in ("start_time",) + (("end_time",) if name == "passages" else ()):
            ty = table.schema.field(col).type
            if str(ty) != "timestamp[ns, tz=UTC]":
                fail(f"{path}: {col} is {ty}")
    cols = {c: table.column(c).to_pylist() for c in table.column_names if not c.endswith("_time")}
    ns = {c: table.column(c).cast("int64").to_pylist() for c in table.column_names if c.endswith("_time")}
    for c in ns:
        same(ns[c], cols[c.replace("_time", "_ns")], f"{path}: {c} as ns")
    extra = set(cols) - set(expected[0] if expected else cols)
    if extra:
        fail(f"{path}: columns not checked: {sorted(extra)}")
    for i, row in enumerate(expected):
        for c, v in row.items():
            same(cols[c][i], v, f"{path}: row {i} column {c}")
    return table


def check_duckdb(runs, reports):
    con = duckdb.connect()
    q = f"""
        SELECT b.sources, b.passage_id, b.sensor_id, p.verdict, p.speed_mps,
               count(*) AS n_bands,
               count(*) FILTER (WHERE b.flag IN ('low', 'high')) AS n_flagged,
               max(b.ratio_db) AS max_db, min(b.ratio_db) AS min_db,
               bool_and(epoch_ns(b.start_time) = b.start_ns) AS time_ok
        FROM read_parquet('{runs}/*/bands.parquet') b
        JOIN read_parquet('{runs}/*/passages.parquet') p USING (sources, passage_id)
        GROUP BY ALL ORDER BY ALL
    """
    got = {(tuple(r[0]), r[1], r[2]): r[3:] for r in con.execute(q).fetchall()}
    want = {}
    for rep in reports:
        for p in rep["passages"]:
            for s in p["sensors"]:
                ratios = [v for v in s["ratio_db"] if v is not None]
                want[(tuple(rep["inputs"]), p["passage_id"], s["sensor_id"])] = (
                    p["verdict"],
                    p["speed_mps"],
                    len(s["band_centre_hz"]),
                    s["n_flagged"],
                    max(ratios) if ratios else None,
                    min(ratios) if ratios else None,
                    True,
                )
    same(sorted(got), sorted(want), "duckdb: (sources, passage, sensor) groups")
    for k, w in want.items():
        for name, a, b in zip(("verdict", "speed", "n_bands", "n_flagged", "max_db", "min_db", "time_ok"), got[k], w):
            same(a, b, f"duckdb {k}: {name}")
    kv = con.execute(
        f"SELECT DISTINCT decode(value) FROM parquet_kv_metadata('{runs}/*/bands.parquet') WHERE decode(key) = 'symtrack.schema'"
    ).fetchall()
    same(kv, [(SCHEMAS["bands"],)], "duckdb: bands schema version")
    return len(got)


def main():
    runs = pathlib.Path(sys.argv[1])
    folders = sorted(d for d in runs.iterdir() if d.is_dir())
    if not folders:
        fail(f"no replay folders in {runs}")
    reports = []
    flagged = 0
    for folder in folders:
        report = json.loads((folder / "report.json").read_text())
        if report["schema"] != "symtrack.replay/1":
            fail(f"{folder}: report schema {report['schema']}")
        reports.append(report)
        passages = expected_passages(report)
        bands = expected_bands(report)
        check_table(folder, "passages", passages)
        check_table(folder, "bands", bands)
        flagged += sum(b["flag"] in ("low", "high") for b in bands)
        print(f"{folder.name}: {len(passages)} passages, {len(bands)} bands equal to the report (pyarrow)")
    if flagged == 0:
        fail("no flagged band in any report: the comparison of flags is vacuous")
    groups = check_duckdb(runs, reports)
    print(f"duckdb over {len(folders)} folders: {groups} (replay, passage, sensor) groups equal to the reports")
    print("OK")


if __name__ == "__main__":
    main()
