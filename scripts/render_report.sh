#!/usr/bin/env bash
# Renders a `symtrack replay --html` report to PNG with headless Chromium (Debian packages
# chromium-headless-shell or chromium). Usage: scripts/render_report.sh REPORT.html OUT.png [WIDTH HEIGHT]
# The page needs no network; Chromium is run without it (--no-sandbox: we may be root).
set -euo pipefail
in=${1:?usage: render_report.sh REPORT.html OUT.png [WIDTH HEIGHT]}
out=${2:?usage: render_report.sh REPORT.html OUT.png [WIDTH HEIGHT]}
w=${3:-1200}
h=${4:-2400}
browser=""
for b in chromium-headless-shell chromium chromium-browser google-chrome; do
    if command -v "$b" >/dev/null 2>&1; then browser=$b; break; fi
done
if [ -z "$browser" ]; then
    echo "render_report.sh: no headless Chromium found (apt-get install chromium-headless-shell)" >&2
    exit 1
fi
abs_in=$(realpath "$in")
abs_out=$(realpath -m "$out")
"$browser" --headless --no-sandbox --disable-gpu --hide-scrollbars \
    --proxy-server='127.0.0.1:9' --proxy-bypass-list='<-loopback>' \
    --window-size="$w,$h" --screenshot="$abs_out" "file://$abs_in" >/dev/null 2>&1
test -s "$abs_out" || { echo "render_report.sh: $browser wrote no $out" >&2; exit 1; }
echo "$out"
