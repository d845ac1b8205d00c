#!/usr/bin/env python3
"""The fault study's table (experiments/faults/README.md).

Reads a sweep folder of experiments/faults/sweep.yaml (one clean run and one
run per fault class on each flight) and prints, per flight and class: the
exit status, FMC-SVIL online APE RMSE and max and the RMSE against the clean
run's, SVIO's APE RMSE, the time in each health state, restarts, the ATM's
fixes accepted and refused, what the pipeline noticed (camera-stream gaps,
repeated and late frames, IMU gaps, unmapped tag ids) and what was injected,
whether any output holds a NaN, and the issue's acceptance check per class:
recoverable classes at most 1.5x the clean RMSE, a moved bundle at most 2x
with its fixes refused, every class without a crash or a NaN.
Usage: experiments/faults/table.py SWEEP_DIR [SWEEP_DIR...]  (several: more seeds,
e.g. a second sweep with grid: {seed: 2..3}; then also the spread over seeds)
"""
import argparse
import csv
import json
import math
import os
import re
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from plot_run import ape, read_tum  # noqa: E402

RECOVERABLE = {"frame_drops", "frame_bursts", "imu_gap", "imu_spikes", "time_jitter", "exposure",
               "bundle_occlusion", "unmapped_tag", "wrong_tag_id"}
MOVED = {"moved_bundle": "pier_1"}
OUTPUTS = ("trajectory.tum", "trajectory_smoothed.tum", "svio.tum", "atm.tum", "svio.cov",
           "atm.csv", "frames.csv", "metrics.json")


def read_status(run_dir):
    try:
        with open(os.path.join(run_dir, "status")) as f:
            return f.read().strip()
    except OSError:
        return "missing"


def has_nan(run_dir):
    """Output files holding a NaN or an infinity as a value."""
    pattern = re.compile(r"(^|[,\s:\[])[-+]?(nan|inf)", re.IGNORECASE)
    found = []
    for name in OUTPUTS:
        path = os.path.join(run_dir, name)
        if not os.path.exists(path):
            continue
        with open(path, errors="replace") as f:
            if any(pattern.search(line) for line in f):
                found.append(name)
    return found


def atm_counts(run_dir, bundle=None):
    """ATM verdicts (all bundles, or one) and the frames with unmapped ids."""
    verdicts, unknown = {}, 0
    try:
        with open(os.path.join(run_dir, "atm.csv")) as f:
            for row in csv.DictReader(f):
                unknown += int(row["unknown_ids"]) > 0
                if bundle is not None and row["bundle"] != bundle:
                    continue
                verdicts[row["verdict"]] = verdicts.get(row["verdict"], 0) + 1
    except (OSError, KeyError, ValueError):
        pass
    return verdicts, unknown


def fault_window(injected):
    """[first start, last end + 30 s] of a run's stream faults (s from the
    flight's start), or None for map faults (the whole flight)."""
    spans = [(float(m.group(1)), float(m.group(2))) for m in
             (re.match(r"^\w+ ([-+.\de]+)-([-+.\de]+) s", text) for text in injected) if m]
    if not spans:
        return None
    return min(a for a, _ in spans), max(b for _, b in spans) + 30.0


def online_rmse_in(run_dir, window):
    """Online APE RMSE over a window of the flight (s from its start)."""
    estimate = read_tum(os.path.join(run_dir, "trajectory.tum"))
    truth = read_tum(os.path.join(run_dir, "groundtruth.tum"))
    if estimate is None or truth is None:
        return math.nan
    errors, inside = ape(estimate, truth)
    t = estimate[:, 0] - truth[0, 0]
    keep = inside & (t >= window[0]) & (t <= window[1])
    return float(np.sqrt(np.mean(errors[keep] ** 2))) if keep.any() else math.nan


def run_row(run_dir, variant):
    status = read_status(run_dir)
    row = {"class": variant, "status": status.split(":")[0]}
    try:
        with open(os.path.join(run_dir, "metrics.json")) as f:
            m = json.load(f)
    except (OSError, ValueError):
        return row
    health = m.get("svio", {}).get("health", {})
    verdicts, unknown = atm_counts(run_dir)
    stream = m.get("frame_stream", {})
    faults = m.get("faults", {})
    injected = {k: v for k, v in faults.items() if k != "injected" and v}
    row.update({
        "online_rmse": m.get("ape", {}).get("rmse", math.nan),
        "online_max": m.get("ape", {}).get("max", math.nan),
        "svio_rmse": m.get("svio", {}).get("ape", {}).get("rmse", math.nan),
        "ok_s": health.get("ok_s", math.nan), "degraded_s": health.get("degraded_s", math.nan),
        "diverged_s": health.get("diverged_s", math.nan),
        "restarts": m.get("svio", {}).get("restarts", 0),
        "accepted": verdicts.get("accepted", 0),
        "refused": sum(v for k, v in verdicts.items() if k not in ("accepted", "no_tags")),
        "noticed": ", ".join(f"{k} {v}" for k, v in (
            ("gaps", stream.get("gaps", 0)), ("missing", stream.get("missing", 0)),
            ("repeated", stream.get("repeated", 0)), ("late", stream.get("out_of_order", 0)),
            ("imu gaps", m.get("imu_gaps", 0)), ("bridged", m.get("imu_gaps_bridged", 0)),
            ("imu spikes", m.get("imu_spikes", 0)), ("imu clipped", m.get("imu_clipped", 0)),
            ("unmapped-id frames", unknown)) if v),
        "injected": ", ".join(f"{k.replace('_', ' ')} {v}" for k, v in injected.items()),
        "nan": ", ".join(has_nan(run_dir)),
        "window": fault_window(faults.get("injected", [])),
        "dir": run_dir,
    })
    if variant in MOVED:
        moved, _ = atm_counts(run_dir, MOVED[variant])
        row["moved_bundle"] = moved
    return row


def judge(row, clean):
    """The acceptance check of one class against its flight's clean run."""
    if row["status"] != "done":
        return "FAIL (" + row["status"] + ")"
    if row.get("nan"):
        return "FAIL (NaN in " + row["nan"] + ")"
    ratio = row["online_rmse"] / clean["online_rmse"] if clean else math.nan
    row["ratio"] = ratio
    if row.get("window") and clean:
        local = online_rmse_in(row["dir"], row["window"])
        row["local"] = (row["window"], local, local / online_rmse_in(clean["dir"], row["window"]))
    if row["class"] in RECOVERABLE:
        return "pass" if ratio <= 1.5 else "FAIL (> 1.5x)"
    if row["class"] in MOVED:
        accepted = row["moved_bundle"].get("accepted", 0)
        if ratio > 2.0:
            return "FAIL (> 2x)"
        return "pass" if accepted == 0 else f"FAIL ({accepted} fixes of the moved bundle accepted)"
    return "pass (no crash, no NaN)"


CLASSES = sorted(name[:-5] for name in os.listdir(
    os.path.join(os.path.dirname(os.path.abspath(__file__)), "faults")) if name.endswith(".yaml"))


def collect(sweep_dirs):
    """{flight: {seed: {class: row}}} from sweep folders (run ids
    FLIGHT_CLASS or FLIGHT_CLASS_seed=N; no seed axis is seed 1)."""
    pattern = re.compile(r"^(.+)_(clean|" + "|".join(CLASSES) + r")(?:_seed=(\d+))?$")
    out = {}
    for sweep_dir in sweep_dirs:
        runs = os.path.join(sweep_dir, "runs")
        for name in sorted(os.listdir(runs)):
            m = pattern.match(name)
            if not m:
                continue
            flight, variant, seed = m.group(1), m.group(2), int(m.group(3) or 1)
            out.setdefault(flight, {}).setdefault(seed, {})[variant] = run_row(
                os.path.join(runs, name), variant)
    return out


def print_seed_table(rows):
    clean = rows.get("clean")
    print("| class | exit | online RMSE / max (m) | x clean | in the fault's window + 30 s: RMSE "
          "(m), x clean | SVIO RMSE (m) | ok / degraded / diverged (s) | restarts | fixes "
          "accepted / refused | noticed | injected | check |")
    print("| --- " * 12 + "|")
    failures = 0
    for variant in ["clean"] + CLASSES:
        row = rows.get(variant)
        if row is None:
            continue
        if "online_rmse" not in row:
            print(f"| {variant} | {row['status']} | | | | | | | | | | |")
            failures += 1
            continue
        verdict = "clean" if variant == "clean" else judge(row, clean)
        failures += verdict.startswith("FAIL")
        ratio = row.get("ratio", 1.0)
        local = ""
        if "local" in row:
            (a, b), rmse, x = row["local"]
            local = f"{a:.0f}-{b:.0f} s: {rmse:.3f}, {x:.2f}"
        print(f"| {variant} | {row['status']} | {row['online_rmse']:.3f} / {row['online_max']:.3f} "
              f"| {ratio:.2f} | {local} | {row['svio_rmse']:.3f} | {row['ok_s']:.1f} / "
              f"{row['degraded_s']:.1f} / {row['diverged_s']:.1f} | {row['restarts']} | "
              f"{row['accepted']} / {row['refused']} | {row['noticed']} | {row['injected']} | "
              f"{verdict} |")
    return failures


def print_spread(by_seed):
    """Online APE RMSE per seed and the mean against the clean runs' mean."""
    seeds = sorted(by_seed)
    print("| class | online RMSE (m), seeds " + ", ".join(map(str, seeds)) +
          " | mean | x clean mean | SVIO RMSE mean (m) |")
    print("| --- " * 5 + "|")
    clean = [by_seed[s].get("clean", {}).get("online_rmse", math.nan) for s in seeds]
    clean_mean = float(np.mean(clean))
    for variant in ["clean"] + CLASSES:
        values = [by_seed[s].get(variant, {}).get("online_rmse", math.nan) for s in seeds]
        svio = [by_seed[s].get(variant, {}).get("svio_rmse", math.nan) for s in seeds]
        if all(math.isnan(v) for v in values):
            continue
        mean = float(np.mean(values))
        print(f"| {variant} | " + ", ".join(f"{v:.3f}" for v in values) +
              f" | {mean:.3f} | {mean / clean_mean:.2f} | {float(np.mean(svio)):.3f} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sweep_dirs", nargs="+", help="sweep folders (several: more seeds)")
    args = parser.parse_args()
    failures = 0
    for flight, by_seed in collect(args.sweep_dirs).items():
        # A clean run has no fault to draw, and on a stationary start the
        # pipeline's seed moves nothing (it seeds the PnP start's RANSAC): a
        # seed without its own clean run is compared with the first seed's.
        first_clean = next((by_seed[s]["clean"] for s in sorted(by_seed) if "clean" in by_seed[s]),
                           None)
        for seed in sorted(by_seed):
            if "clean" not in by_seed[seed] and first_clean is not None:
                by_seed[seed]["clean"] = first_clean
            print(f"\n## {flight}, seed {seed}\n")
            failures += print_seed_table(by_seed[seed])
        if len(by_seed) > 1:
            print(f"\n## {flight}: the spread over seeds\n")
            print_spread(by_seed)
    print(f"\n{failures} class runs fail the acceptance check")


if __name__ == "__main__":
    main()
