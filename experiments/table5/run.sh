#!/usr/bin/env bash
# Reproduction of the paper's simulation study (Sec. 4.2, Table 5): the Zigzag
# and S-shaped flights, sunny and cloudy, each run once through FMC-SVIL
# (configs/pipelines/fmc_svil.yaml), which also reports SVIO alone (aligned at
# its first pose, the paper's way); plus the field-bridge pair (the analogue of
# Table 8's sunny/cloudy split). Prints Table 5 beside the paper's figures and
# writes the plots of each run (Figs. 12, 13, 19).
# Usage: experiments/table5/run.sh [OUT_DIR] [FLIGHTS...]
#   default flights: zigzag_sunny zigzag_cloudy s_shape_sunny s_shape_cloudy
#                    field_bridge_sunny field_bridge_cloudy
# Each flight is rendered on the fly; expect ~15-20 min per flight on 2 cores.
# PIPELINE=... selects another pipeline (e.g. configs/pipelines/fmc_svil_joint.yaml).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
OUT=${1:-$ROOT/build/table5}
shift || true
FLIGHTS=("$@")
[ ${#FLIGHTS[@]} -eq 0 ] && FLIGHTS=(zigzag_sunny zigzag_cloudy s_shape_sunny s_shape_cloudy
                                      field_bridge_sunny field_bridge_cloudy)
FMC=${FMC_SVIL:-$ROOT/build/bin/fmc-svil}
PIPELINE=${PIPELINE:-$ROOT/configs/pipelines/fmc_svil.yaml}
mkdir -p "$OUT"
for flight in "${FLIGHTS[@]}"; do
  if [ -f "$OUT/$flight/metrics.json" ]; then
    echo "== $flight (done, kept; delete $OUT/$flight to rerun)"
    continue
  fi
  echo "== $flight"
  if ! "$FMC" run "$PIPELINE" --data "$ROOT/configs/sim/$flight.yaml" --out "$OUT/$flight" \
      2> "$OUT/$flight.log" > "$OUT/$flight.txt"; then
    echo "   failed: $(tail -1 "$OUT/$flight.log")"
    continue
  fi
  /usr/bin/python3 "$ROOT/scripts/plot_run.py" "$OUT/$flight" > /dev/null
done
/usr/bin/python3 "$ROOT/experiments/table5/table.py" "$OUT" "${FLIGHTS[@]}" | tee "$OUT/table5.txt"
