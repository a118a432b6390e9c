#!/usr/bin/env bash
# Long fuzz run of MCAP bag reading and recovery (tests/bag_fuzz.rs, test fuzz_bags_many):
#
#   scripts/fuzz_bags.sh [CASES [SEED [JOBS]]]      defaults: 1000000 cases, seed 1, 2 workers
#
# Runs niced (the machine is shared), prints the totals and writes them into
# docs/robustness.md, section "MCAP bags" (between the fuzz-bags markers). Exits non-zero if
# any case panicked, aborted, hung or broke a checked property; reproduce one case with
#   SYMTRACK_FUZZ_SEED=<seed> SYMTRACK_FUZZ_CASE=<i> \
#     cargo test --release --test bag_fuzz fuzz_one_case -- --ignored --nocapture
set -euo pipefail
cd "$(dirname "$0")/.."
export SYMTRACK_FUZZ_CASES="${1:-1000000}"
export SYMTRACK_FUZZ_SEED="${2:-1}"
export SYMTRACK_FUZZ_JOBS="${3:-2}"
# SYMTRACK_FUZZ_STOP_AT="<time>" (anything `date -d` reads, e.g. 06:45 or "+60 min"):
# no case starts after it; the document then records the cases that ran, of those planned.
if [ -n "${SYMTRACK_FUZZ_STOP_AT:-}" ]; then
    export SYMTRACK_FUZZ_DEADLINE_UNIX="$(date -u -d "$SYMTRACK_FUZZ_STOP_AT" +%s)"
fi
export SYMTRACK_FUZZ_CONDITIONS="$(nproc) cores shared, load average $(cut -d' ' -f1 /proc/loadavg) at the start, $(date -u +%Y-%m-%d)"
# Build, then run the test binary itself (cargo would hold the build-directory lock for hours).
exe=$(nice -n 19 cargo test --release --test bag_fuzz --no-run --message-format=json 2>/dev/null |
    python3 -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "bag_fuzz" and m.get("executable"):
        print(m["executable"])')
# Run a copy: a rebuild during the run must not replace the binary the driver re-executes.
copy="$(mktemp "${TMPDIR:-/tmp}/symtrack-fuzz_bags_many.XXXXXX")"
trap 'rm -f "$copy"' EXIT
cp "$exe" "$copy" && chmod u+x "$copy"
nice -n 19 "$copy" --exact fuzz_bags_many --ignored --nocapture
