#!/usr/bin/python3
"""Fig. 9 of the paper from `fmc-svil lab` results: the mean absolute error of
the tag measurement (per frame, mean of x and y) against the distance (over
all angles) and against the angle (over all distances), per case.

usage: scripts/plot_lab.py DIR   (reads DIR/lab_results.csv, writes DIR/lab_*.png)
"""
import csv
import json
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

LABELS = {
    "single_tag": "Case 1: one tag, one camera",
    "bundle_mono": "Case 2: bundle, one camera",
    "bundle_stereo": "Case 3: bundle, stereo (paper)",
    "joint": "Case 4: joint corners (ours)",
}


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    directory = sys.argv[1]
    # Stations count as the summary counts them (see summary.json).
    fraction = 0.1
    if os.path.exists(directory + "/summary.json"):
        with open(directory + "/summary.json") as f:
            fraction = json.load(f).get("min_frames_fraction", fraction)
    rows = []
    with open(directory + "/lab_results.csv") as f:
        for r in csv.DictReader(f):
            if int(r["frames_used"]) >= max(1.0, fraction * int(r["frames"])):
                rows.append(r)
    if not rows:
        sys.exit("plot_lab.py: no station with an accepted measurement")
    for axis, key, unit, name in (("distance", "distance_m", "m", "lab_vs_distance.png"),
                                  ("angle", "angle_deg", "deg", "lab_vs_angle.png")):
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
        cases = [c for c in LABELS if any(r["case"] == c for r in rows)]
        for i, case in enumerate(cases):
            groups = defaultdict(list)
            for r in rows:
                if r["case"] == case:
                    groups[float(r[key])].append(float(r["ae_mean_m"]))
            xs = sorted(groups)
            means = [np.mean(groups[x]) for x in xs]
            spread = [np.std(groups[x]) for x in xs]
            offset = (i - (len(cases) - 1) / 2) * (0.06 if axis == "distance" else 0.8)
            ax.errorbar(np.array(xs) + offset, means, yerr=spread, marker="o", capsize=3,
                        label=LABELS[case])
        ax.set_xlabel(f"{axis} [{unit}]")
        ax.set_ylabel("mean absolute error [m]")
        ax.set_title(f"Tag measurement error against {axis} (cf. Fig. 9)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(f"{directory}/{name}", dpi=120)
        plt.close(fig)
        print(f"wrote {directory}/{name}")


if __name__ == "__main__":
    main()
