#!/usr/bin/env python3
"""The robustness study's table (experiments/robustness/README.md).

Reads a sweep folder of `fmc-svil run` runs (experiments/robustness/sweep.yaml)
and prints, per flight: SVIO APE RMSE and max (aligned at its first pose, the
paper's way), SVIO's final drift in % of the path, the window's restarts and
rebuilds, time degraded, FMC-SVIL online APE RMSE and max; then the mean, worst and
median per flight kind, and the issue's acceptance checks.
Usage: experiments/robustness/table.py SWEEP_DIR [--csv OUT.csv]
"""
import argparse
import json
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from plot_run import align_first_pose, ape, read_tum  # noqa: E402

COLUMNS = ["svio_rmse", "svio_max", "drift_pct", "restarts", "rebuilds", "degraded_s",
           "online_rmse", "online_max"]


def run_row(run_dir):
    """The table's figures of one finished run, or None (an interrupted or
    failed run writes its metrics too: only a run the sweep marked done counts)."""
    try:
        with open(os.path.join(run_dir, "status")) as f:
            if f.read().strip() != "done":
                return None
    except OSError:
        pass
    try:
        with open(os.path.join(run_dir, "metrics.json")) as f:
            metrics = json.load(f)
    except (OSError, ValueError):
        return None
    svio, truth = read_tum(os.path.join(run_dir, "svio.tum")), read_tum(
        os.path.join(run_dir, "groundtruth.tum"))
    if svio is None or truth is None or "svio" not in metrics:
        return None
    aligned = align_first_pose(svio, truth)
    errors, inside = ape(aligned, truth)
    errors = errors[inside]
    path = np.sum(np.linalg.norm(np.diff(truth[:, 1:4], axis=0), axis=1))
    health = metrics["svio"].get("health", {})
    online = metrics.get("ape", {})
    return {
        "svio_rmse": float(np.sqrt(np.mean(errors ** 2))),
        "svio_max": float(errors.max()),
        "drift_pct": 100.0 * float(errors[-1]) / path,
        "restarts": metrics["svio"].get("restarts", float("nan")),
        "rebuilds": metrics["svio"].get("rebuilds", float("nan")),
        "degraded_s": health.get("degraded_s", float("nan")),
        "online_rmse": online.get("rmse", float("nan")),
        "online_max": online.get("max", float("nan")),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", help="sweep folder (fmc-svil sweep ... --out DIR)")
    parser.add_argument("--csv", help="also write the per-flight rows here")
    args = parser.parse_args()
    runs_dir = os.path.join(args.sweep, "runs")
    if not os.path.isdir(runs_dir):
        sys.exit(f"{args.sweep}: no runs/ folder (is this a sweep folder?)")
    rows = {}
    for name in sorted(os.listdir(runs_dir)):
        row = run_row(os.path.join(runs_dir, name))
        if row is not None:
            rows[name] = row
    if not rows:
        sys.exit(f"{args.sweep}: no finished run yet")
    header = f"{'flight':28s}" + "".join(f"{c:>12s}" for c in COLUMNS)
    print(header)
    for name, r in rows.items():
        print(f"{name:28s}" + "".join(f"{r[c]:12.3f}" for c in COLUMNS))
    kinds = sorted({n.rsplit("_seed=", 1)[0] for n in rows})
    print()
    for kind in kinds:
        members = {n: r for n, r in rows.items() if n.rsplit("_seed=", 1)[0] == kind}
        for label, f in (("mean", np.mean), ("median", np.median), ("worst", np.max)):
            values = [f([r[c] for r in members.values()]) for c in COLUMNS]
            print(f"{kind + ' ' + label + f' ({len(members)})':28s}" +
                  "".join(f"{v:12.3f}" for v in values))
        worst = max(members, key=lambda n: members[n]["svio_max"])
        print(f"  worst {kind}: {worst} (SVIO max {members[worst]['svio_max']:.3f} m)")
    failing = [n for n, r in rows.items()
               if r["svio_max"] > 3.0 or r["drift_pct"] > 1.0 or r["online_max"] > 2.0]
    print(f"\nacceptance (SVIO max <= 3 m, drift <= 1 %, FMC-SVIL online max <= 2 m): "
          f"{len(rows) - len(failing)} of {len(rows)} flights hold"
          + (": fail " + ", ".join(failing) if failing else ""))
    if args.csv:
        with open(args.csv, "w") as out:
            out.write("flight," + ",".join(COLUMNS) + "\n")
            for name, r in rows.items():
                out.write(name + "," + ",".join(f"{r[c]:.6g}" for c in COLUMNS) + "\n")


if __name__ == "__main__":
    main()
