#!/usr/bin/env bash
# Drift-model streams for the weights study without rendering (seconds each):
# ground truth, a VIO-like drifting odometry and tag fixes with covariances
# (fmc-svil simulate-drift) on the Zigzag and S-shaped paths, seeds 1..N.
# Usage: experiments/weights/make_drift_flights.sh [OUT=results/weights/drift] [N=10]
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${1:-$ROOT/results/weights/drift}
N=${2:-10}
FMC=${FMC_SVIL:-$ROOT/build/bin/fmc-svil}
for seed in $(seq "$N"); do
  "$FMC" simulate-drift "$ROOT/configs/sim/fusion_demo.yaml" --seed "$seed" --out "$OUT/zigzag_seed=$seed" > /dev/null
  "$FMC" simulate-drift "$ROOT/configs/sim/s_shaped.yaml" --seed "$seed" --out "$OUT/s_shape_seed=$seed" > /dev/null
done
echo "wrote $N seeds of zigzag and s_shape drift flights to $OUT"
