#!/bin/bash
# The report of the demo batch in a real browser (headless Chromium, Debian's package, installed
# with apt-get when missing): the page loads with no console errors and no failed requests, the
# features table has one row per image, clicking a header sorts it (the page's own #selftest, read
# back from the DOM), and a 1280x800 screenshot is not blank.
#
#   scripts/test-report-browser.sh SEMVIS_BINARY
set -euo pipefail
semvis=$(realpath "${1:?usage: $0 SEMVIS_BINARY}")
root=$(cd "$(dirname "$0")/.." && pwd)

tmp=$(mktemp -d /tmp/semvis-report.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
# The demo batch: the shipped micrographs, a broken copy and a text file, with figures.
mkdir -p "$tmp/in"
cp "$root"/data/micrographs/*.tif "$root"/data/micrographs/*.png "$tmp/in/"
head -c 400 "$root/data/micrographs/fbm_h030_256x192_8bit_zeissbar.tif" >"$tmp/in/broken.tif"
echo "specimen notes" >"$tmp/in/notes.txt"
"$semvis" analyze "$tmp/in" --out "$tmp/out" --figures --report --quiet || [ $? -eq 2 ]
page="$tmp/out/report.html"
images=$(($(wc -l <"$tmp/out/features.csv") - 1))
# shellcheck source=scripts/chromium.sh
source "$root/scripts/chromium.sh"
run_browser dom --dump-dom "file://$page#selftest" >"$tmp/dom.html"
result=$(grep -o '<pre id="selftest-result">[^<]*' "$tmp/dom.html" | sed 's/.*>//' || true)
echo "test-report: $result"
# One row per image, sorted both ways by a click on a header, and every image of the page loaded
# (a thumbnail and five figures per image): no failed request.
expected="selftest rows=$images sorted=yes images=$((6 * images)) broken=0"
[ "$result" = "$expected" ] || { echo "test-report: expected '$expected'" >&2; exit 1; }
# Console errors and failed requests show in the log as CONSOLE messages and net errors.
if grep -E 'CONSOLE.*(Uncaught|Error|Failed to load)|net::ERR_' "$tmp/console-dom.log"; then
  echo "test-report: the page logged errors (above)" >&2
  exit 1
fi
run_browser shot --screenshot="$tmp/shot.png" --window-size=1280,800 "file://$page" >/dev/null
# Not blank: the screenshot's grey levels span a range (semvis reads PNGs).
span=$("$semvis" heightfield "$tmp/shot.png" --crop none --json |
  awk -F': ' '/"max":/ {gsub(/,/, "", $2); hi = $2} /"min":/ {gsub(/,/, "", $2); lo = $2}
              END {print hi - lo}')
echo "test-report: screenshot 1280x800, grey-level span $span; page $(wc -c <"$page") bytes, $images images"
awk -v s="$span" 'BEGIN {exit !(s > 50)}' ||
  { echo "test-report: the screenshot is blank" >&2; exit 1; }
