#!/usr/bin/python3
"""Summary table and plots of an fmc-svil sweep (DIR/results.csv).

    scripts/plot_sweep.py DIR [--metric ape_rmse] [--no-plots]

Prints, and writes to DIR/summary.md, a table with one row per setting
(flight, variant and every varied key except `seed`): the number of runs
done, and mean, std, min and max of the metric over the seeds. Writes
DIR/sweep_<metric>_vs_<axis>.png for each axis that takes more than one
value (the mean with the spread across seeds as error bars, every run as a
dot), and DIR/sweep_<metric>_variants.png when the sweep has variants.
The default metric is the global APE RMSE (ape_rmse), falling back to
svio_ape_rmse for SVIO-only pipelines.
"""
import argparse
import csv
import math
import os
import sys


def read_results(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
            fields = rows[0].keys() if rows else []
    except OSError as e:
        sys.exit(f"plot_sweep: {path}: {e.strerror}")
    if not rows:
        sys.exit(f"plot_sweep: {path}: no runs")
    header = list(fields)
    if header[:3] != ["run", "flight", "variant"] or "status" not in header:
        sys.exit(f"plot_sweep: {path}:1: expected run,flight,variant,...,status,...")
    axes = header[3:header.index("status")]
    return rows, axes


def number(text):
    try:
        v = float(text)
        return v if math.isfinite(v) else None
    except (TypeError, ValueError):
        return None


def statistics(values):
    n = len(values)
    if n == 0:
        return None
    mean = sum(values) / n
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else 0.0
    return n, mean, std, min(values), max(values)


def setting_key(row, axes):
    return tuple([row["flight"], row["variant"]] + [row[a] for a in axes if a != "seed"])


def summary(rows, axes, metric):
    groups = {}
    for row in rows:
        groups.setdefault(setting_key(row, axes), []).append(row)
    varied = [a for a in axes if a != "seed"]
    has_variants = any(r["variant"] for r in rows)
    head = ["flight"] + (["variant"] if has_variants else []) + varied
    lines = ["| " + " | ".join(head + ["runs", f"{metric} mean", "std", "min", "max"]) + " |",
             "|" + "---|" * (len(head) + 5)]
    for key, members in groups.items():
        values = [number(r[metric]) for r in members if r["status"] == "done"]
        values = [v for v in values if v is not None]
        s = statistics(values)
        cells = [key[0]] + ([key[1]] if has_variants else []) + list(key[2:])
        failed = sum(r["status"] != "done" for r in members)
        runs = f"{len(values)}" + (f" ({failed} not done)" if failed else "")
        stats = [f"{s[1]:.3f}", f"{s[2]:.3f}", f"{s[3]:.3f}", f"{s[4]:.3f}"] if s else ["-"] * 4
        lines.append("| " + " | ".join(cells + [runs] + stats) + " |")
    return "\n".join(lines)


def plot(rows, axes, metric, directory):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    done = [r for r in rows if r["status"] == "done" and number(r[metric]) is not None]
    written = []
    lines_of = sorted({(r["flight"], r["variant"]) for r in done})
    for axis in axes:
        values = sorted({r[axis] for r in done}, key=lambda v: (number(v) is None, number(v), v))
        if axis == "seed" or len(values) < 2:
            continue
        numeric = all(number(v) is not None for v in values)
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        for i, (flight, variant) in enumerate(lines_of):
            xs, means, stds = [], [], []
            for j, v in enumerate(values):
                ys = [number(r[metric]) for r in done
                      if r["flight"] == flight and r["variant"] == variant and r[axis] == v]
                if not ys:
                    continue
                x = number(v) if numeric else j
                s = statistics(ys)
                xs.append(x)
                means.append(s[1])
                stds.append(s[2])
                ax.scatter([x] * len(ys), ys, s=10, alpha=0.35, color=f"C{i}")
            label = flight + (f" / {variant}" if variant else "")
            ax.errorbar(xs, means, yerr=stds, marker="o", capsize=3, color=f"C{i}", label=label)
        if not numeric:
            ax.set_xticks(range(len(values)))
            ax.set_xticklabels(values, rotation=20, ha="right")
        ax.set_xlabel(axis)
        ax.set_ylabel(f"{metric} (m)")
        ax.set_title(f"{metric} against {axis} (mean and spread over seeds)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        safe = "".join(c if c.isalnum() or c in "._-" else "-" for c in axis)
        path = os.path.join(directory, f"sweep_{metric}_vs_{safe}.png")
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    variants = sorted({r["variant"] for r in done if r["variant"]})
    if len(variants) > 1:
        flights = sorted({r["flight"] for r in done})
        fig, ax = plt.subplots(figsize=(6.4, 4.0))
        width = 0.8 / len(flights)
        for i, flight in enumerate(flights):
            for j, variant in enumerate(variants):
                ys = [number(r[metric]) for r in done
                      if r["flight"] == flight and r["variant"] == variant]
                if not ys:
                    continue
                s = statistics(ys)
                x = j + (i - (len(flights) - 1) / 2) * width
                ax.bar(x, s[1], width, yerr=s[2], capsize=3, color=f"C{i}",
                       label=flight if j == 0 else None)
                ax.scatter([x] * len(ys), ys, s=8, color="k", alpha=0.4)
        ax.set_xticks(range(len(variants)))
        ax.set_xticklabels(variants, rotation=20, ha="right")
        ax.set_ylabel(f"{metric} (m)")
        ax.set_title(f"{metric} per variant (mean, spread over seeds)")
        ax.grid(alpha=0.3, axis="y")
        ax.legend(fontsize=8)
        fig.tight_layout()
        path = os.path.join(directory, f"sweep_{metric}_variants.png")
        fig.savefig(path, dpi=120)
        plt.close(fig)
        written.append(path)
    return written


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dir", help="sweep output folder (with results.csv)")
    parser.add_argument("--metric", help="results.csv column (default ape_rmse, else svio_ape_rmse)")
    parser.add_argument("--no-plots", action="store_true", help="the table only")
    args = parser.parse_args()
    rows, axes = read_results(os.path.join(args.dir, "results.csv"))
    metric = args.metric
    if metric is None:
        metric = "ape_rmse" if any(number(r.get("ape_rmse")) is not None for r in rows) \
            else "svio_ape_rmse"
    if metric not in rows[0]:
        sys.exit(f"plot_sweep: no column '{metric}' in results.csv (columns: {', '.join(rows[0])})")
    table = summary(rows, axes, metric)
    print(table)
    with open(os.path.join(args.dir, "summary.md"), "w") as f:
        f.write(table + "\n")
    if not args.no_plots:
        for path in plot(rows, axes, metric, args.dir):
            print(f"wrote {path}")


if __name__ == "__main__":
    main()
