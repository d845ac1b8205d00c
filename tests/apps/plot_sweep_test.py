#!/usr/bin/python3
"""scripts/plot_sweep.py on a made-up results.csv: the summary's mean and
spread over seeds per setting, a not-done run counted apart, and one plot per
varied axis plus the variants plot.

usage: plot_sweep_test.py SOURCE_DIR WORK_DIR
"""
import os
import statistics
import subprocess
import sys


def main():
    source, work = sys.argv[1], os.path.join(sys.argv[2], "plot_sweep_test")
    os.makedirs(work, exist_ok=True)
    header = ("run,flight,variant,fusion.factors[absolute_pose].weight.value,seed,status,"
              "ape_rmse,svio_ape_rmse,error")
    rows, expected = [], {}
    for variant in ("paper", "adaptive"):
        for weight in ("0.5", "0.9"):
            values = []
            for seed in (1, 2, 3):
                v = 0.1 * seed + (0.5 if variant == "paper" else 0.2) + float(weight)
                values.append(v)
                rows.append(f"zz_{variant}_{weight}_{seed},zz,{variant},{weight},{seed},done,"
                            f"{v},{2 * v},")
            expected[(variant, weight)] = values
    rows.append('zz_paper_0.5_4,zz,paper,0.5,4,failed,,,"bad, key"')
    with open(os.path.join(work, "results.csv"), "w") as f:
        f.write(header + "\n" + "\n".join(rows) + "\n")
    out = subprocess.run(["/usr/bin/python3", os.path.join(source, "scripts", "plot_sweep.py"), work],
                         capture_output=True, text=True)
    if out.returncode != 0:
        print(out.stdout, out.stderr)
        return 1
    table = open(os.path.join(work, "summary.md")).read().splitlines()
    failures = 0
    for (variant, weight), values in expected.items():
        line = next((l for l in table if f"| zz | {variant} | {weight} |" in l), None)
        want = f"{statistics.mean(values):.3f} | {statistics.stdev(values):.3f}"
        if line is None or want not in line:
            print(f"FAIL: {variant} {weight}: want '{want}' in {line}")
            failures += 1
    if not any("| zz | paper | 0.5 | 3 (1 not done) |" in l for l in table):
        print("FAIL: the failed run is not counted apart:\n" + "\n".join(table))
        failures += 1
    for name in ("sweep_ape_rmse_vs_fusion.factors-absolute_pose-.weight.value.png",
                 "sweep_ape_rmse_variants.png"):
        path = os.path.join(work, name)
        if not os.path.isfile(path) or os.path.getsize(path) < 1000:
            print(f"FAIL: {path} missing")
            failures += 1
    if not failures:
        print("PASS")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
