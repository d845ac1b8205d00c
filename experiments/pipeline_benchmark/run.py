#!/usr/bin/python3
"""The whole pipeline's cost on one core (issue 36).

Runs `fmc-svil run PIPELINE --data FLIGHT --threads 1` pinned to one core
(taskset) for each variant: the paper's pipeline and the joint one, each with
the predicted tag search (atm.search.predicted=true) and with every frame
searched in full (the default). Prints per stage the milliseconds per frame
(mean, p95, max: frames.csv, atm.csv), the CPU time (user + sys of the run)
over the flight's duration, the peak resident memory, the tag fixes accepted
and the online APE, and writes them to OUT/benchmark.json.

Usage: experiments/pipeline_benchmark/run.py FLIGHT [--out DIR] [--core N]
       [--variants paper,paper_full,joint,joint_full] [--fmc PATH]
FLIGHT is a pre-rendered flight (`fmc-svil simulate CONFIG --out FLIGHT`, an
EuRoC folder of PNGs, or its ROS 2 bag FLIGHT/flight_ros2 with `--ros2 mcap`:
raw images, as a camera driver gives them), so that rendering is not counted.
"pipeline / flight" is the stages' own time; CPU / flight adds reading and
decoding the input (PNG decoding alone is ~40 % of a run on the EuRoC folder).
"""
import argparse
import csv
import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
VARIANTS = {
    "paper": ("configs/pipelines/fmc_svil.yaml", ["atm.search.predicted=true"]),
    "paper_full": ("configs/pipelines/fmc_svil.yaml", ["atm.search.predicted=false"]),
    "joint": ("configs/pipelines/fmc_svil_joint.yaml", ["atm.search.predicted=true"]),
    "joint_full": ("configs/pipelines/fmc_svil_joint.yaml", ["atm.search.predicted=false"]),
}


def column(path, name):
    """The numeric values of one column of a CSV file (empty cells skipped)."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if name not in (reader.fieldnames or []):
            sys.exit(f"{path}: no column '{name}'")
        return np.array([float(r[name]) for r in reader if r[name] != ""])


def frame_totals(frames, atm):
    """Per stereo frame: its own event (the frontend beside the ATM, atm.csv
    frame_ms) plus its window solve (frames.csv backend_ms, run when the IMU
    reaches the frame), matched by stamp."""
    with open(frames, newline="") as f:
        backend = {r["t_s"]: float(r["backend_ms"]) for r in csv.DictReader(f)}
    with open(atm, newline="") as f:
        return np.array([float(r["frame_ms"]) + backend.get(r["t_s"], 0.0)
                         for r in csv.DictReader(f)])


def stats(values):
    if len(values) == 0:
        return {"mean": 0.0, "p95": 0.0, "max": 0.0}
    return {"mean": float(np.mean(values)), "p95": float(np.percentile(values, 95)),
            "max": float(np.max(values))}


def run_variant(fmc, flight, out, core, pipeline, sets):
    os.makedirs(out, exist_ok=True)
    cmd = ["taskset", "-c", str(core), fmc, "run", os.path.join(ROOT, pipeline), "--data", flight,
           "--out", out, "--threads", "1", "--quiet"]
    for s in sets:
        cmd += ["--set", s]
    with open(os.path.join(out, "benchmark.log"), "w") as log:
        child = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(child.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"{' '.join(cmd)} failed (exit {os.waitstatus_to_exitcode(status)}); "
                 f"see {out}/benchmark.log")
    timing = json.load(open(os.path.join(out, "timing.json")))
    frames, atm = os.path.join(out, "frames.csv"), os.path.join(out, "atm.csv")
    with open(atm, newline="") as f:
        verdicts = [r["verdict"] for r in csv.DictReader(f)]
    metrics_path = os.path.join(out, "metrics.json")
    metrics = json.load(open(metrics_path)) if os.path.exists(metrics_path) else {}
    cpu_s = usage.ru_utime + usage.ru_stime
    return {
        "command": " ".join(cmd),
        "frames": timing["frames"],
        "flight_s": timing["flight_s"],
        "cpu_s": cpu_s,
        "cpu_over_flight": cpu_s / max(timing["flight_s"], 1e-9),
        # The pipeline's stages (on one core their wall time is CPU time); the
        # rest of cpu_s reads and decodes the input and writes the outputs.
        "pipeline_s": timing["total_s"]["work"],
        "peak_resident_mib": timing["peak_resident_mib"],
        "frontend_ms": stats(column(frames, "frontend_ms")),
        "backend_ms": stats(column(frames, "backend_ms")),
        "atm_ms": stats(column(atm, "atm_ms")),
        "fusion_ms_mean": timing["ms_per_frame"]["fusion"],
        "frame_ms": stats(frame_totals(frames, atm)),
        "tag_search_frames": timing.get("tag_search_frames", {}),
        "fixes": sum(v == "accepted" for v in verdicts),
        "ape_online_rmse_m": metrics.get("ape", {}).get("rmse"),
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("flight", help="pre-rendered EuRoC folder")
    parser.add_argument("--out", default=os.path.join(ROOT, "build", "pipeline_benchmark"))
    parser.add_argument("--core", type=int, default=0, help="the core to pin the run to")
    parser.add_argument("--variants", default="paper,paper_full",
                        help="comma-separated, of: " + ", ".join(VARIANTS))
    parser.add_argument("--fmc", default=os.environ.get("FMC_SVIL",
                                                        os.path.join(ROOT, "build/bin/fmc-svil")))
    args = parser.parse_args()
    if not os.path.exists(args.flight):
        sys.exit(f"{args.flight}: no such flight; render one with "
                 "`fmc-svil simulate CONFIG --out FLIGHT [--ros2 mcap]`")
    names = [v for v in args.variants.split(",") if v]
    for v in names:
        if v not in VARIANTS:
            sys.exit(f"--variants: unknown variant '{v}' (valid: {', '.join(VARIANTS)})")
    results = {}
    for v in names:
        print(f"pipeline_benchmark: {v} ...", flush=True)
        pipeline, sets = VARIANTS[v]
        results[v] = run_variant(args.fmc, os.path.abspath(args.flight),
                                 os.path.join(args.out, v), args.core, pipeline, sets)
    path = os.path.join(args.out, "benchmark.json")
    with open(path, "w") as f:
        json.dump({"flight": os.path.abspath(args.flight), "variants": results}, f, indent=1)
    print(f"\n{args.flight}, one core (taskset -c {args.core}), --threads 1")
    print("| variant | frontend ms (mean/p95/max) | backend ms | ATM ms | fusion ms | frame ms "
          "| CPU / flight | pipeline / flight | peak MiB | fixes | APE online (m) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for v, r in results.items():
        def s(k):
            return "{mean:.2f} / {p95:.2f} / {max:.1f}".format(**r[k])
        ape = r["ape_online_rmse_m"]
        print(f"| {v} | {s('frontend_ms')} | {s('backend_ms')} | {s('atm_ms')} | "
              f"{r['fusion_ms_mean']:.2f} | {s('frame_ms')} | {r['cpu_over_flight']:.3f} "
              f"({r['cpu_s']:.1f} s) | {r['pipeline_s'] / max(r['flight_s'], 1e-9):.3f} | "
              f"{r['peak_resident_mib']:.1f} | {r['fixes']} | "
              f"{'-' if ape is None else f'{ape:.3f}'} |")
    print("targets: CPU / flight <= 0.2, ATM mean <= 3 ms, frame p95 < 33 ms, peak <= 150 MiB")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
