#!/usr/bin/env bash
# Long fuzz run of CDR decoding, parameter files and monitor event sequences
# (tests/input_fuzz.rs, test fuzz_inputs_many):
#
#   scripts/fuzz_inputs.sh [CASES [SEED]]      defaults: 1000000 cases (60 % cdr, 20 % yaml,
#                                              20 % pipeline), seed 1
#   SYMTRACK_FUZZ_CASES_CDR / _YAML / _PIPELINE set one target's count (0 skips it and
#   keeps its row in the document).
#
# Runs niced (the machine is shared), prints the totals and writes them into
# docs/robustness.md (between the fuzz-inputs markers). Exits non-zero if any case panicked,
# hung or broke a checked property; reproduce one case with
#   SYMTRACK_FUZZ_TARGET=<cdr|yaml|pipeline> SYMTRACK_FUZZ_SEED=<seed> SYMTRACK_FUZZ_CASE=<i> \
#     cargo test --release --test input_fuzz fuzz_one_input -- --ignored --nocapture
set -euo pipefail
cd "$(dirname "$0")/.."
export SYMTRACK_FUZZ_CASES="${1:-1000000}"
export SYMTRACK_FUZZ_SEED="${2:-1}"
# SYMTRACK_FUZZ_STOP_AT="<time>" (anything `date -d` reads, e.g. 06:45 or "+60 min"):
# no case starts after it; the document then records the cases that ran, of those planned.
if [ -n "${SYMTRACK_FUZZ_STOP_AT:-}" ]; then
    export SYMTRACK_FUZZ_DEADLINE_UNIX="$(date -u -d "$SYMTRACK_FUZZ_STOP_AT" +%s)"
fi
export SYMTRACK_FUZZ_CONDITIONS="$(nproc) cores shared, load average $(cut -d' ' -f1 /proc/loadavg) at the start, $(date -u +%Y-%m-%d)"
# Build, then run the test binary itself (cargo would hold the build-directory lock for hours).
exe=$(nice -n 19 cargo test --release --test input_fuzz --no-run --message-format=json 2>/dev/null |
    python3 -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "input_fuzz" and m.get("executable"):
        print(m["executable"])')
# Run a copy: a rebuild during the run must not replace the binary the driver re-executes.
copy="$(mktemp "${TMPDIR:-/tmp}/symtrack-fuzz_inputs_many.XXXXXX")"
trap 'rm -f "$copy"' EXIT
cp "$exe" "$copy" && chmod u+x "$copy"
nice -n 19 "$copy" --exact fuzz_inputs_many --ignored --nocapture
