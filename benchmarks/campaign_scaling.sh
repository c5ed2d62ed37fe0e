#!/usr/bin/env bash
# Parallel efficiency and per-run overhead of campaigns (docs/scale-out.md):
#   benchmarks/campaign_scaling.sh BUILD_DIR WORK_DIR [RUNS] [DURATION]
# 1. RUNS Monte-Carlo draws of DURATION s at mpirun -np 1 and -np 2, and threaded with 1 and 2
#    threads: wall time, efficiency T(np1) / (2 T(np2)); the outputs must be the same bytes.
# 2. 5000 tiny Riccati solves (n = 4): the per-run cost of the MPI path against the threaded one.
# Prints /proc/loadavg before each step: the machine may be shared.
set -euo pipefail
build=${1:?build dir}; work=${2:?work dir}; runs=${3:-2000}; duration=${4:-1}
kestrel=$build/bin/kestrel
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
mpirun="mpirun --oversubscribe --mca btl_vader_single_copy_mechanism none"
mkdir -p "$work"
if [ ! -f "$work/design/design.json" ]; then
  echo '{"weights": {"source": "biquad", "rho_gimbal": 8, "rho_lens": 22}}' > "$work/s7.json"
  "$kestrel" dualstage design --config "$work/s7.json" --out "$work/design" > /dev/null
fi
mc="dualstage montecarlo --runs $runs --duration $duration --design $work/design/design.json"
timed() {  # label, command...: wall and CPU seconds of the whole command, the campaign's own
  local label=$1; shift  # time (rank 0's last progress line) and the load average before
  local load; load=$(cut -d' ' -f1-3 /proc/loadavg)
  /usr/bin/time -f "%e %U %S" -o "$work/$label.time" "$@" > /dev/null 2> "$work/$label.err"
  read -r wall user sys < "$work/$label.time"
  printf '%-11s wall %7.2f s  cpu %7.2f s  | %s | load %s\n' "$label" "$wall" \
    "$(echo "$user + $sys" | bc)" "$(tail -n 1 "$work/$label.err" | sed 's/^[^:]*: //')" "$load"
}
timed np1 $mpirun -np 1 "$kestrel" $mc --out "$work/np1"
timed np2 $mpirun -np 2 "$kestrel" $mc --out "$work/np2"
timed threads1 "$kestrel" $mc --threads 1 --out "$work/threads1"
timed threads2 "$kestrel" $mc --threads 2 --out "$work/threads2"
for d in np2 threads1 threads2; do
  cmp "$work/np1/runs.jsonl" "$work/$d/runs.jsonl" && cmp "$work/np1/montecarlo.json" \
    "$work/$d/montecarlo.json" && echo "$d: same bytes as np1"
done
ls -l "$work/np1"
sweep="bench riccati --suite random --sweep n=4;method=schur;repeat=5000"
timed sweep_np2 $mpirun -np 2 "$kestrel" $sweep --out "$work/sweep_np2"
timed sweep_t2 "$kestrel" $sweep --threads 2 --out "$work/sweep_t2"
timed sweep_np1 $mpirun -np 1 "$kestrel" $sweep --out "$work/sweep_np1"
timed sweep_t1 "$kestrel" $sweep --threads 1 --out "$work/sweep_t1"
timed mpirun_true $mpirun -np 2 true
echo "load after: $(cat /proc/loadavg)"
