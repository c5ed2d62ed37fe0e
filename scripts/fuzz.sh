#!/usr/bin/env bash
# Builds the libFuzzer targets with clang and runs each for a bounded time (default 60 s each;
# `scripts/fuzz.sh 60 mat_frf config_yaml` runs only the named targets). A run slower than
# -timeout seconds counts as a hang and one above -rss_limit_mb (also the largest single
# allocation) as a memory bomb: both are crashes. Crashes go to build/fuzz/crashes/; copy each
# reproducer into fuzz/corpus/<target>/ once fixed, so that ctest replays it.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
cmake --preset fuzz
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  read -r -a targets <<<"$(tr ';' ' ' <build/fuzz/fuzz_targets.txt)"
fi
cmake --build --preset fuzz --parallel "$(nproc)" --target "${targets[@]/#/fuzz_}"
mkdir -p build/fuzz/crashes
for target in "${targets[@]}"; do
  corpus="build/fuzz/corpus/$target"
  mkdir -p "$corpus"
  cp -n fuzz/corpus/"$target"/* "$corpus"/ 2>/dev/null || true
  echo "fuzz_$target: ${seconds}s"
  ./build/fuzz/bin/fuzz_"$target" -max_total_time="$seconds" -max_len=8192 -timeout=10 \
    -rss_limit_mb=1024 -artifact_prefix=build/fuzz/crashes/"$target"- "$corpus"
done
