#!/usr/bin/env bash
# Configures, builds and runs the whole test suite (preset "release" unless given), then, for
# the release preset, the static checks of .clang-tidy (scripts/clang-tidy.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
preset="${1:-release}"
cmake --preset "$preset"
cmake --build --preset "$preset" --parallel "$(nproc)"
ctest --preset "$preset"
if [ "$preset" = release ]; then
  ./scripts/clang-tidy.sh "build/$preset"
fi
