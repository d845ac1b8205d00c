#!/usr/bin/env bash
# SVIO speed and memory on the Zigzag flight, one thread (issue 5's targets:
# >= 3x faster than real time on one core, < 200 MB peak resident).
# Renders the flight to an EuRoC folder first (so decoding, not rendering,
# is the only input cost), then runs `fmc-svil svio --threads 1` on it and
# prints the per-frame frontend and backend time, the real-time factor (flight
# time / SVIO work) and the peak resident memory.
# Usage: experiments/svio_benchmark/run.sh [OUT_DIR] [DURATION_S]   (~2.8 GiB of PNGs
# for the whole cloudy Zigzag; DURATION_S limits it)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${1:-$ROOT/build/svio_benchmark}
DURATION=${2:-60}
FMC=${FMC_SVIL:-$ROOT/build/bin/fmc-svil}
FLIGHT=$OUT/zigzag_cloudy
if [ ! -f "$FLIGHT/mav0/imu0/data.csv" ]; then
  "$FMC" simulate "$ROOT/configs/sim/zigzag_cloudy.yaml" --out "$FLIGHT" --duration "$DURATION" --quiet
fi
"$FMC" svio "$ROOT/configs/pipelines/fmc_fusion.yaml" --data "$FLIGHT" --out "$OUT/run" --threads 1 --quiet
echo "targets: real-time factor >= 3 on one core, peak resident < 200 MiB"
