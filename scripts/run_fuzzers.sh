#!/usr/bin/env bash
# Runs Perfuse's libFuzzer targets (tests/fuzz, built in the PERFUSE_FUZZ configuration: make fuzz).
#
#   run_fuzzers.sh [--runs N | --seconds S] [--bin DIR] [--work DIR] [--jobs J] [TARGET...]
#
# Each target (default: every *_fuzz in --bin) starts from its seed corpus tests/fuzz/corpus/TARGET and
# its working corpus WORK/TARGET/corpus (kept between runs: what a longer run found seeds the next);
# --runs N runs N inputs from a fixed seed (ctest's smoke run, which starts from the seeds alone),
# --seconds S runs for S seconds. A crash, a sanitizer report, a leak, a timeout (10 s an input) or an
# input past 2 GiB of memory fails the run; its input is kept as WORK/TARGET/crash-… (or leak-, timeout-,
# oom-) to turn into a regression test beside the parser. The last lines are one per target: executions,
# coverage (libFuzzer's edges "cov" and features "ft") and the corpus size.
set -u -o pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
runs="" seconds="" bin="$here/build-sanitize/fuzz" work="" jobs=1
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --seconds) seconds="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --jobs) jobs="$2"; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    -*) echo "run_fuzzers.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
if [ -z "$runs" ] && [ -z "$seconds" ]; then seconds=600; fi
[ -n "$work" ] || work="$(dirname "$bin")/fuzz-work"
if [ ! -d "$bin" ]; then
  echo "run_fuzzers.sh: no fuzz targets in $bin (build them: make fuzz, or cmake -DPERFUSE_FUZZ=ON with clang)" >&2
  exit 1
fi
if [ ${#targets[@]} -eq 0 ]; then
  for f in "$bin"/*_fuzz; do [ -x "$f" ] && targets+=("$(basename "$f" _fuzz)"); done
fi
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:strict_string_checks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1:suppressions=$here/tests/sanitizers/ubsan.supp}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$here/tests/sanitizers/lsan.supp:print_suppressions=0}"

status=0
summary=()
for name in "${targets[@]}"; do
  binary="$bin/${name}_fuzz" seeds="$here/tests/fuzz/corpus/$name" dir="$work/$name"
  if [ ! -x "$binary" ]; then echo "run_fuzzers.sh: $binary: no such fuzz target" >&2; status=1; continue; fi
  if [ ! -d "$seeds" ]; then echo "run_fuzzers.sh: $seeds: no seed corpus" >&2; status=1; continue; fi
  mkdir -p "$dir"
  limit=(-max_total_time="$seconds")
  if [ -n "$runs" ]; then
    rm -rf "$dir/corpus"
    limit=(-runs="$runs" -seed=1)
  fi
  mkdir -p "$dir/corpus"
  log="$dir/log.txt"
  extra=()
  [ "$jobs" -gt 1 ] && extra=(-fork="$jobs")
  # tests/fuzz/TARGET.options: libFuzzer flags of that target alone, one a line (# comments).
  if [ -f "$here/tests/fuzz/$name.options" ]; then
    while read -r flag; do [ -n "$flag" ] && [ "${flag#\#}" = "$flag" ] && extra+=("$flag"); done <"$here/tests/fuzz/$name.options"
  fi
  "$binary" "${limit[@]}" "${extra[@]}" -max_len=16384 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$dir/" "$dir/corpus" "$seeds" >"$log" 2>&1
  rc=$?
  execs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | tail -1 | grep -o '[0-9]*$')"
  last="$(grep -E '^#[0-9]+' "$log" | tail -1)"
  cov="$(grep -o 'cov: [0-9]*' <<<"$last" | grep -o '[0-9]*')"
  ft="$(grep -o 'ft: [0-9]*' <<<"$last" | grep -o '[0-9]*')"
  corpus="$(find "$dir/corpus" "$seeds" -type f | wc -l)"
  if [ $rc -ne 0 ]; then
    status=1
    echo "=== $name: FAILED (exit $rc); the log is $log, the input $(ls "$dir"/crash-* "$dir"/leak-* "$dir"/timeout-* "$dir"/oom-* 2>/dev/null | head -1)"
    grep -E 'ERROR|runtime error|SUMMARY|terminate|what\(\)' "$log" | head -20
  fi
  summary+=("$(printf '%-18s %10s execs  cov %6s  ft %7s  corpus %6s  %s' "$name" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$corpus" "$([ $rc -eq 0 ] && echo ok || echo FAILED)")")
done
printf '%s\n' "${summary[@]}"
exit $status
