#!/bin/bash
# Fuzzing of the readers of hostile input (`make fuzz`): each cargo-fuzz target of fuzz/ runs for
# FUZZ_SECONDS (default 60) under libFuzzer, from its seeds (fuzz/corpus/<target>/) and past
# crashes (fuzz/regressions/<target>/), with a working corpus in fuzz/target/fuzz-corpus/<target>/
# so that the committed seeds stay as they are. Prints the executions done per target and fails
# if any target crashed, hung (-timeout) or ran out of memory (-rss_limit_mb); libFuzzer's input
# is then in fuzz/artifacts/<target>/ and its log in fuzz/target/fuzz-logs/<target>.log.
#
#   scripts/fuzz.sh [TARGET...]            (all targets when none is named)
#   FUZZ_SECONDS=600 scripts/fuzz.sh npy
#
# Needs the nightly toolchain (installed with rustup when missing) and cargo-fuzz (installed with
# `cargo install cargo-fuzz` when missing).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cargo=${CARGO:-cargo}
seconds=${FUZZ_SECONDS:-60}
rss_limit_mb=2048
timeout_s=5
all_targets=(micrograph vendor_text npy edge_list csv_table)
if [ $# -gt 0 ]; then targets=("$@"); else targets=("${all_targets[@]}"); fi

if ! "$cargo" +nightly --version >/dev/null 2>&1; then
  if ! command -v rustup >/dev/null; then
    echo "fuzz: no nightly toolchain and no rustup to install it" >&2
    exit 1
  fi
  echo "fuzz: installing the nightly toolchain with rustup"
  rustup toolchain install nightly --profile minimal
fi
if ! "$cargo" fuzz --version >/dev/null 2>&1; then
  echo "fuzz: installing cargo-fuzz"
  "$cargo" install cargo-fuzz
fi

cd "$root/fuzz"
# Release build with debug assertions and overflow checks (-a): an overflow is a crash too.
flags=(-O -a)
"$cargo" +nightly fuzz build "${flags[@]}"
mkdir -p target/fuzz-logs

failed=()
summary=()
for t in "${targets[@]}"; do
  [ -d "corpus/$t" ] || { echo "fuzz: no target $t (targets: ${all_targets[*]})" >&2; exit 1; }
  work="target/fuzz-corpus/$t"
  mkdir -p "$work"
  inputs=("$work" "corpus/$t")
  [ -d "regressions/$t" ] && inputs+=("regressions/$t")
  log="target/fuzz-logs/$t.log"
  echo "fuzz: $t for $seconds s (log: fuzz/$log)"
  status=0
  "$cargo" +nightly fuzz run "${flags[@]}" "$t" "${inputs[@]}" -- \
    -max_total_time="$seconds" -rss_limit_mb="$rss_limit_mb" -timeout="$timeout_s" \
    -print_final_stats=1 >"$log" 2>&1 || status=$?
  # libFuzzer's final stats, and its "Done N runs in S second(s)" for the time spent fuzzing.
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -n 1)
  secs=$(sed -n 's/^Done [0-9]* runs in \([0-9]*\) second.*/\1/p' "$log" | tail -n 1)
  line="$t: ${execs:-?} executions in ${secs:-?} s (peak RSS ${rss:-?} MB)"
  if [ "$status" -ne 0 ]; then
    line="$line: FAILED (exit $status)"
    failed+=("$t")
    grep -A1 -E "^==[0-9]+== ERROR|panicked at|Test unit written to|out-of-memory|ALARM" "$log" \
      | head -n 20 >&2 || true
  fi
  echo "fuzz: $line"
  summary+=("$line")
done

echo
echo "fuzz summary (FUZZ_SECONDS=$seconds, -rss_limit_mb=$rss_limit_mb, -timeout=$timeout_s):"
printf '  %s\n' "${summary[@]}"
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz: ${failed[*]} failed; the inputs are in fuzz/artifacts/<target>/ (replay one with" >&2
  echo "  cd fuzz && cargo +nightly fuzz run -O -a <target> artifacts/<target>/<file>)" >&2
  exit 1
fi
