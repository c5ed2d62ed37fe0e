#!/usr/bin/env bash
# Builds Kestrel and runs its main job on the bundled default data, writing out/: `kestrel design`
# on data/dualstage/default.json (the seed paper's dual-stage H-inf design checked against the
# bundled measured FRFs, the time-domain cases AH vs conventional, a Monte-Carlo run, the generated
# controller compiled and replayed bit for bit, out/design/summary.json and out/design/report.html),
# plus the analysis of the bundled stage models (data/models/) and the certified W1 weights fitted
# to data/frf/, and `kestrel design` with recipe loop on data/loop/voice-coil.yaml (a single-loop
# controller for a voice-coil actuator from five synthetic runs, certified on them).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake --preset release
cmake --build --preset release --parallel "$(nproc)" --target kestrel
kestrel=./build/release/bin/kestrel
models=data/models
out=out
mkdir -p "$out"

for model in gimbal_nominal gimbal_measured msl_nominal; do
  echo "== $model" >&2
  "$kestrel" info --model "$models/$model.json" --out "$out/$model.info.json"
  "$kestrel" zeros --model "$models/$model.json" --out "$out/$model.zeros.json"
  "$kestrel" freqresp --model "$models/$model.json" --wmin 0.1 --wmax 1e5 --points 600 \
    --out "$out/$model.bode.csv"
  # The controller runs at 10 kHz: the discrete plant it sees.
  "$kestrel" c2d --model "$models/$model.json" --ts 1e-4 --method zoh --out "$out/$model.d10k.json"
  "$kestrel" freqresp --model "$out/$model.d10k.json" --wmin 0.1 --wmax 31415 --points 600 \
    --out "$out/$model.d10k.bode.csv"
done
for stage in gimbal msl; do
  echo "== W1 for $stage (from data/frf/${stage}_run*.csv)" >&2
  "$kestrel" weights fit --frf data/frf/"$stage"_run{1,2,3,4}.csv \
    --nominal "$models/${stage}_nominal.json" --out "$out/w1_$stage.json" \
    --report "$out/w1_$stage.report.json" --plot "$out/w1_$stage.svg"
done
"$kestrel" weights perf --ms 1.5 --wb 50.24 --a 0.01 --out "$out/w2.json"
"$kestrel" hinfnorm --model "$models/msl_nominal.json" --out "$out/msl_nominal.hinf.json"
"$kestrel" step --model "$models/msl_nominal.json" --tfinal 0.02 --out "$out/msl_nominal.step.csv"
"$kestrel" norm --model "$models/msl_nominal.json" --h2 --out "$out/msl_nominal.h2.json"
echo "== kestrel design (data/dualstage/default.json)" >&2
"$kestrel" design --config data/dualstage/default.json --out "$out/design" --runs 100
echo "== kestrel design (data/loop/voice-coil.yaml: recipe loop, your own plant)" >&2
"$kestrel" design --config data/loop/voice-coil.yaml --out "$out/voice-coil"
echo "main job: wrote $(find "$out" -type f | wc -l) files to $out/" >&2
