#!/usr/bin/env bash
# Runs the checks of .clang-tidy over the sources of the base, the floors and the CLI (not the
# tests, benchmarks or generated code) with the compile commands of a configured build
# directory (default build/release). Any finding fails (WarningsAsErrors in .clang-tidy).
set -uo pipefail
cd "$(dirname "$0")/.."
build="${1:-build/release}"
if [ ! -f "$build/compile_commands.json" ]; then
  echo "clang-tidy.sh: $build/compile_commands.json not found (configure first)" >&2
  exit 1
fi
tidy=$(command -v run-clang-tidy || command -v run-clang-tidy-14 || true)
if [ -z "$tidy" ]; then
  echo "clang-tidy.sh: run-clang-tidy not found (apt-get install clang-tidy)" >&2
  exit 1
fi
log=$(mktemp)
trap 'rm -f "$log"' EXIT
"$tidy" -quiet -p "$build" -j "$(nproc)" "$PWD/(base|solvers|lib|weights|apps)/.*\.cpp$" \
  > "$log" 2>&1
status=$?
# The findings, without clang-tidy's per-file chatter.
grep -v -E "^([0-9]+ warnings? (and [0-9]+ errors? )?generated|Suppressed [0-9]+ warnings|Use -header-filter|clang-tidy-14 |Enabled checks:|Running clang-tidy)" "$log" || true
if [ "$status" -ne 0 ]; then
  echo "clang-tidy.sh: findings above (checks: .clang-tidy)" >&2
  exit 1
fi
echo "clang-tidy.sh: no findings"
