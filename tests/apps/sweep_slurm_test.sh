#!/usr/bin/env bash
# The sweep's Slurm path for real: a single-node Slurm on localhost
# (scripts/slurm_local), `fmc-svil sweep --slurm` submitting a job array of a
# tiny sweep, every task finishing, and `--collect` gathering the results.
# Exit 77 (skipped) with the reason where Slurm cannot start.
#   usage: sweep_slurm_test.sh FMC_SVIL SOURCE_DIR WORK_DIR
set -euo pipefail
fmc=$1
source=$2
work=$3/sweep_slurm_test
rm -rf "$work"
mkdir -p "$work"

cluster="$work/slurm"
if ! "$source/scripts/slurm_local" start "$cluster" > "$work/slurm_local.log" 2>&1; then
  echo "SKIPPED: $(tail -1 "$work/slurm_local.log")"
  exit 77
fi
trap '"$source/scripts/slurm_local" stop "$cluster"' EXIT
export SLURM_CONF="$cluster/slurm.conf"

cat > "$work/sweep.yaml" <<EOF
pipeline: $source/configs/pipelines/fmc_svil.yaml
flights:
  - {name: demo, data: $source/configs/sim/demo.yaml, duration: 1.2}
grid:
  seed: 1..3
slurm: {cpus_per_task: 1, time: "00:10:00"}
EOF
out="$work/out"
"$fmc" sweep "$work/sweep.yaml" --out "$out" --slurm --jobs 2 | tee "$work/submit.log"
job=$(sed -n 's/^sweep: submitted Slurm job array \([0-9]*\).*/\1/p' "$work/submit.log")
[ -n "$job" ] || { echo "FAIL: no job id in the sbatch output"; exit 1; }
grep -q -- "--array=0-2%2" "$out/slurm/sweep.sbatch" || { echo "FAIL: array line"; exit 1; }

# Wait for the array to leave the queue (at most 5 minutes).
for _ in $(seq 300); do
  if [ -z "$(squeue -h -j "$job" 2>/dev/null)" ]; then break; fi
  sleep 1
done
[ -z "$(squeue -h -j "$job" 2>/dev/null)" ] || { echo "FAIL: job $job still queued"; exit 1; }

"$fmc" sweep --collect "$out"
done_rows=$(grep -c ',done,' "$out/results.csv" || true)
if [ "$done_rows" -ne 3 ]; then
  echo "FAIL: $done_rows of 3 runs done"
  cat "$out/results.csv" "$out"/slurm/task_*.log || true
  exit 1
fi
# A second submission finds nothing to do.
"$fmc" sweep "$work/sweep.yaml" --out "$out" --slurm | grep -q "all 3 runs are done" ||
  { echo "FAIL: resubmission of a finished sweep"; exit 1; }
echo "PASS: job array $job ran 3 runs on a local single-node Slurm"
