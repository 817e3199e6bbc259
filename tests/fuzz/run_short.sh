#!/usr/bin/env bash
# One harness in ctest: replays every input of the committed corpus, then fuzzes for SECONDS
# (new inputs into SCRATCH, crash/leak/timeout artifacts into SCRATCH/artifacts/). Exit status
# non-zero on any finding. Prints the execution count and the findings. The mutations follow a
# fixed seed (SIGNLOC_FUZZ_SEED, default 1) so that a test run is repeatable; exploring is the
# job of scripts/fuzz, whose long runs take a fresh seed each time.
#
#   run_short.sh HARNESS CORPUS_DIR SECONDS SCRATCH_DIR
set -euo pipefail
harness=$1 corpus=$2 seconds=$3 scratch=$4
rm -rf "${scratch}"
mkdir -p "${scratch}/new" "${scratch}/artifacts"
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
status=0
"${harness}" -seed="${SIGNLOC_FUZZ_SEED:-1}" -max_total_time="${seconds}" -timeout=10 -rss_limit_mb=2048 -max_len=1048576 \
  -print_final_stats=1 -artifact_prefix="${scratch}/artifacts/" \
  "${scratch}/new" "${corpus}" >"${scratch}/log" 2>&1 || status=$?
execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "${scratch}/log" | tail -1)
findings=$(find "${scratch}/artifacts" -type f | wc -l)
echo "$(basename "${harness}"): ${execs:-?} execs in ${seconds} s + corpus replay, ${findings} findings, exit ${status}"
if [ "${status}" -ne 0 ] || [ "${findings}" -ne 0 ]; then
  tail -60 "${scratch}/log"
  exit 1
fi
