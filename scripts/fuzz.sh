#!/usr/bin/env bash
# Fuzz every file reader: build the cargo-fuzz targets of fuzz/ once, run each for SECONDS
# (default 60) and print one row per target.
#
#   scripts/fuzz.sh          # 60 s per target
#   scripts/fuzz.sh 600      # 10 min per target
#
# Targets (fuzz/fuzz_targets/): session_load, dataset_csv, finger_toml (the TOML and
# `--set KEY=VALUE` overrides), model_json, reference_csv. Each checks: no panic, a refusal
# is one line naming the file, accepted input round-trips where the format has a writer.
#
# * Build: `cargo fuzz build -s none -a` (no sanitizer: safe Rust; debug assertions and
#   overflow checks on), stable toolchain with RUSTC_BOOTSTRAP=1 for the -Z flags cargo fuzz
#   passes. cargo-fuzz is installed (`cargo install cargo-fuzz --locked`) when missing.
#   fuzz/.cargo/config.toml sets fuzz/rustc-wrapper.sh (csv_core without comparison tracing).
# * Corpus: each run starts from a scratch copy of the tracked seeds
#   (fuzz/corpus/<target>/seed-*), so runs are comparable and the tracked corpus does not
#   grow; the scratch directory is deleted afterwards. The dictionary fuzz/dict/<target>.dict
#   is passed with -dict= when present.
# * Crashes (panics, timeouts over 10 s, out-of-memory over 2 GB) are written by libFuzzer
#   to fuzz/artifacts/<target>/ (ignored by git) with the run's log beside them; libFuzzer
#   stops a target at its first crash. Reproduce one with
#   `cd fuzz && RUSTC_BOOTSTRAP=1 cargo fuzz run -s none -a <target> artifacts/<target>/crash-…`,
#   then keep it as a regression under tests/data/fuzz/<target>/ (tests/fuzz_regressions.rs).
#
# Columns: executions (libFuzzer's stat::number_of_executed_units), exec/s
# (stat::average_exec_per_sec), crashes (new files in fuzz/artifacts/<target>/), corpus files
# at the start → end, and libFuzzer's coverage counters cov: (edges) and ft: (features) on the
# INITED line (after the seeds) → the last line of the run.
#
# Exit status: 0 when no target crashed, 1 when one did, 2 on a usage or build error.
set -euo pipefail
cd "$(dirname "$0")/.."

secs="${1:-60}"
if ! [[ "$secs" =~ ^[1-9][0-9]*$ ]]; then
  echo "usage: scripts/fuzz.sh [SECONDS]   (a whole number of seconds per target, default 60)" >&2
  exit 2
fi

export RUSTC_BOOTSTRAP=1
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "cargo-fuzz is missing: cargo install cargo-fuzz --locked" >&2
  cargo install cargo-fuzz --locked
fi

echo "building the fuzz targets (cargo fuzz build -s none -a) …" >&2
if ! (cd fuzz && cargo fuzz build -s none -a); then
  echo "error: the fuzz targets do not build" >&2
  exit 2
fi
mapfile -t targets < <(cd fuzz && cargo fuzz list)
if [ "${#targets[@]}" -eq 0 ]; then
  echo "error: cargo fuzz list names no target" >&2
  exit 2
fi
triple="$(rustc -vV | sed -n 's/^host: //p')"
bin_dir="fuzz/target/$triple/release"

scratch="$(mktemp -d "${TMPDIR:-/tmp}/softpid-fuzz.XXXXXX")"
trap 'rm -rf "$scratch"' EXIT

# The cov: and ft: counters of a libFuzzer status line, as "cov ft" ("- -" when absent).
counters() {
  local line="$1"
  if [[ "$line" =~ cov:\ ([0-9]+)\ ft:\ ([0-9]+) ]]; then
    echo "${BASH_REMATCH[1]} ${BASH_REMATCH[2]}"
  else
    echo "- -"
  fi
}

count_files() {
  find "$1" -maxdepth 1 -type f | wc -l | tr -d ' '
}

rows=()
failed=0
for t in "${targets[@]}"; do
  corpus="$scratch/corpus/$t"
  artifacts="fuzz/artifacts/$t"
  mkdir -p "$corpus" "$artifacts"
  if compgen -G "fuzz/corpus/$t/seed-*" >/dev/null; then
    cp fuzz/corpus/"$t"/seed-* "$corpus"/
  else
    echo "warning: $t has no seeds in fuzz/corpus/$t/ (seed-*)" >&2
  fi
  dict=()
  if [ -f "fuzz/dict/$t.dict" ]; then
    dict=("-dict=fuzz/dict/$t.dict")
  fi
  start_files="$(count_files "$corpus")"
  artifacts_before="$(count_files "$artifacts")"
  log="$scratch/$t.log"
  echo "fuzzing $t for $secs s …" >&2
  rc=0
  "$bin_dir/$t" "$corpus" "${dict[@]}" -max_total_time="$secs" -print_final_stats=1 \
    -timeout=10 -rss_limit_mb=2048 -artifact_prefix="$artifacts/" >"$log" 2>&1 || rc=$?

  execs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)"
  rate="$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)"
  read -r cov0 ft0 < <(counters "$(grep -a -m 1 'INITED' "$log" || true)")
  read -r cov1 ft1 < <(counters "$(grep -a ' cov: ' "$log" | tail -n 1 || true)")
  end_files="$(count_files "$corpus")"
  crashes=$(($(count_files "$artifacts") - artifacts_before))
  if [ "$rc" -ne 0 ] && [ "$crashes" -eq 0 ]; then
    crashes=1 # a crash libFuzzer could not write out (or a failure to start): see the log
  fi
  if [ "$crashes" -gt 0 ]; then
    failed=1
    cp "$log" "$artifacts/run-$(date +%Y%m%d-%H%M%S).log"
    echo "  $t: exit status $rc; log and inputs in $artifacts/" >&2
    grep -a -m 3 -E 'panicked at|^SUMMARY|Test unit written' "$log" | sed 's/^/    /' >&2 || true
  fi
  rows+=("$(printf '%-14s %12s %8s %7s %15s %15s %15s' "$t" "${execs:--}" "${rate:--}" \
    "$crashes" "$start_files → $end_files" "$cov0 → $cov1" "$ft0 → $ft1")")
done

echo
printf '%-14s %12s %8s %7s %15s %15s %15s\n' target executions exec/s crashes "corpus files" \
  "cov" "ft"
for r in "${rows[@]}"; do
  echo "$r"
done
echo "($secs s per target; corpora started from the tracked seeds)"
exit "$failed"
