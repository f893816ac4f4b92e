#!/bin/bash
# Screenshots of the demo's report for README.md and docs/tutorial.md (`make docs`, after `make
# demo`), by headless Chromium (Debian's package, installed with apt-get when missing):
# docs/report-summary.png (the top of the page: summary, feature histograms, the features table).
#
#   scripts/docs-screenshots.sh REPORT.html OUT_DIR
set -euo pipefail
page=$(realpath "${1:?usage: $0 REPORT.html OUT_DIR}")
out=${2:?usage: $0 REPORT.html OUT_DIR}
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d /tmp/semvis-docs.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
# shellcheck source=scripts/chromium.sh
source "$root/scripts/chromium.sh"
mkdir -p "$out"
run_browser summary --screenshot="$tmp/summary.png" --window-size=1280,900 "file://$page"
# Atomic: a screenshot is whole or absent.
mv -f "$tmp/summary.png" "$out/report-summary.png"
echo "docs: $out/report-summary.png"
