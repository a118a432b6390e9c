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
export SYMTRACK_FUZZ_CONDITIONS="$(nproc) cores shared, load average $(cut -d' ' -f1 /proc/loadavg) at the start, $(date -u +%Y-%m-%d)"
# Build, then run the test binary itself (cargo would hold the build-directory lock for hours).
exe=$(nice -n 19 cargo test --release --test bag_fuzz --no-run --message-format=json 2>/dev/null |
    python3 -c 'import json,sys
for l in sys.stdin:
    m = json.loads(l)
    if m.get("reason") == "compiler-artifact" and m["target"]["name"] == "bag_fuzz" and m.get("executable"):
        print(m["executable"])')
exec nice -n 19 "$exe" --exact fuzz_bags_many --ignored --nocapture
