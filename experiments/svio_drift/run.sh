#!/usr/bin/env bash
# SVIO alone on the simulator's Zigzag and S-shaped flights, sunny and cloudy
# (paper Sec. 4.2, Table 5's SVIO rows), aligned at the first pose only.
# Usage: experiments/svio_drift/run.sh [OUT_DIR] [DURATION_S]
# Each flight is rendered on the fly (no images on disk); one run per flight
# takes about as long as rendering it (~10 min for the Zigzag on 2 cores).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${1:-$ROOT/build/svio_drift}
DURATION=${2:-0}
FMC=${FMC_SVIL:-$ROOT/build/bin/fmc-svil}
PIPELINE=${PIPELINE:-$ROOT/configs/pipelines/fmc_fusion.yaml}
mkdir -p "$OUT"
for flight in zigzag_sunny zigzag_cloudy s_shape_sunny s_shape_cloudy; do
  args=(svio "$PIPELINE" --sim "$ROOT/configs/sim/$flight.yaml" --out "$OUT/$flight")
  [ "$DURATION" != 0 ] && args+=(--duration "$DURATION")
  echo "== $flight"
  "$FMC" "${args[@]}" 2>"$OUT/$flight.log" | tee "$OUT/$flight.txt"
done
# Table 5 (SVIO rows): the paper's RMSE beside ours.
/usr/bin/python3 - "$OUT" <<'PY'
import json, sys, os
out = sys.argv[1]
paper = {"zigzag": 2.077, "s_shape": 3.464}
print(f"{'flight':16s} {'RMSE':>7s} {'mean':>7s} {'max':>7s} {'drift %':>8s} {'paper':>7s} {'target':>7s}")
for f in ["zigzag_sunny", "zigzag_cloudy", "s_shape_sunny", "s_shape_cloudy"]:
    try:
        m = json.load(open(os.path.join(out, f, "metrics.json")))
        d = json.load(open(os.path.join(out, f, "drift.json")))
    except OSError:
        print(f"{f:16s} (no result)"); continue
    p = paper[f.rsplit("_", 1)[0]]
    a = m["ape"]
    print(f"{f:16s} {a['rmse']:7.3f} {a['mean']:7.3f} {a['max']:7.3f} {d['final_drift_percent']:8.2f} {p:7.3f} {p/3:7.3f}")
PY
