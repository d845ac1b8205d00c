#!/usr/bin/python3
"""Table 5 of the paper beside ours, from the metrics.json of each run.

usage: table.py OUT_DIR FLIGHT...   (OUT_DIR/FLIGHT/metrics.json)
"""
import json
import os
import sys

# Paper, Table 5: RMSE, mean, median, std, min, max (m).
PAPER = {
    ("zigzag", "SVIO"): (2.077, 1.981, 1.900, 0.626, 0.002, 3.320),
    ("zigzag", "FMC-SVIL"): (0.845, 0.710, 0.638, 0.460, 0.001, 1.608),
    ("s_shape", "SVIO"): (3.464, 3.102, 2.743, 1.541, 0.006, 6.824),
    ("s_shape", "FMC-SVIL"): (1.032, 0.800, 0.775, 0.651, 0.005, 2.495),
}
KEYS = ("rmse", "mean", "median", "std", "min", "max")


def row(label, values):
    return f"{label:34s}" + "".join(f"{v:9.3f}" for v in values)


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    out, flights = sys.argv[1], sys.argv[2:]
    print(f"{'Trajectory / method':34s}" + "".join(f"{k:>9s}" for k in
                                                   ("RMSE", "Mean", "Median", "Std", "Min", "Max")))
    for flight in flights:
        path = os.path.join(out, flight, "metrics.json")
        try:
            with open(path) as f:
                m = json.load(f)
        except (OSError, ValueError) as e:
            print(f"{flight:34s} (no result: {e})")
            continue
        shape = flight.rsplit("_", 1)[0]
        length = m["svio"].get("path_length_m", 0.0)
        print(f"{flight} ({length:.0f} m, {m.get('duration_s', 0):.0f} s)")
        for method, metrics in (("SVIO", m["svio"]), ("FMC-SVIL", m)):
            if "ape" not in metrics:
                continue
            print(row(f"  {method} (ours)", [metrics["ape"][k] for k in KEYS]))
            if (shape, method) in PAPER:
                print(row(f"  {method} (paper)", PAPER[(shape, method)]))
        if "ape" in m and "ape" in m["svio"]:
            ratio = m["ape"]["rmse"] / max(m["svio"]["ape"]["rmse"], 1e-9)
            print(f"  FMC-SVIL / SVIO RMSE: {ratio:.2f}")


if __name__ == "__main__":
    main()
