#!/usr/bin/python3
"""`fmc-svil eval --json` against the evo reference transcription on the
shared real trajectories (TUM fr1/xyz, EuRoC V1_02), for alignments none,
se3, sim3 and origin: every statistic must agree to 1e-6.

usage: eval_matches_evo.py FMC_SVIL SHARED_DIR     (exit 77 = skipped)
"""
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    cli, shared = sys.argv[1], sys.argv[2]
    evo = os.path.join(shared, "data", "real", "evo")
    if not os.path.isdir(evo):
        print(f"SKIP: {evo} is absent (real test data lives beside the checkout in ../shared)")
        return 77
    cases = [
        ("freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-rgbdslam.txt"),
        ("V102_groundtruth.csv", "V102.txt"),
    ]
    failures = 0
    for gt, est in cases:
        for align in ("none", "se3", "sim3", "origin"):
            gt_path, est_path = os.path.join(evo, gt), os.path.join(evo, est)
            ours = json.loads(subprocess.check_output([cli, "eval", "--gt", gt_path, "--est", est_path,
                                                      "--align", align, "--json"]))
            ref = json.loads(subprocess.check_output([sys.executable, os.path.join(HERE, "evo_reference.py"),
                                                     gt_path, est_path, align]))
            line = f"{est:28s} {align:6s} pairs {ours['pairs']:5d}  APE rmse {ours['ape']['rmse']:.6f}"
            ok = ours["pairs"] == ref["pairs"]
            for metric in ("ape", "rpe"):
                for key in ("rmse", "mean", "median", "std", "min", "max"):
                    if abs(ours[metric][key] - ref[metric][key]) > 1e-6:
                        ok = False
                        line += f"\n    {metric}.{key}: fmc-svil {ours[metric][key]:.9f} vs evo {ref[metric][key]:.9f}"
            print(("ok   " if ok else "FAIL ") + line)
            failures += 0 if ok else 1
    print("all comparisons agree" if not failures else f"{failures} comparisons disagree")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
