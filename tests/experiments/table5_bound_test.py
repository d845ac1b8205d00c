#!/usr/bin/python3
"""experiments/table5/bound.py on a made-up run whose figures are known in closed form.

The drone flies along world x at 1 m/s; SVIO's IR frame is the world turned 30 deg
about z and shifted, and SVIO overstates the distance by c (a scale error along the
motion, which no yaw can absorb). With fixes at 0 s and 10 s:
  SVIO aligned at its first pose errs by c t            -> RMSE c sqrt(mean t^2)
  re-aligned at each fix, by c (t - t_fix)              -> RMSE over both gaps
  best yaw + translation per gap leaves c (t - mean)    -> RMSE c std(t) within each gap
and the online file equals the truth (0).

usage: table5_bound_test.py SOURCE_DIR WORK_DIR
"""
import math
import os
import re
import subprocess
import sys

import numpy as np


def write_tum(path, t, p, q):
    with open(path, "w") as f:
        for ti, pi in zip(t, p):
            f.write(f"{ti:.9f} {pi[0]:.9f} {pi[1]:.9f} {pi[2]:.9f} {q[0]:.9f} {q[1]:.9f} {q[2]:.9f} {q[3]:.9f}\n")


def main():
    source, work = sys.argv[1], os.path.join(sys.argv[2], "table5_bound_test")
    os.makedirs(work, exist_ok=True)
    c = 0.02
    t = np.arange(0.0, 20.0, 1.0 / 30.0)
    t0 = 1.7e9
    p_world = np.stack([t, np.zeros_like(t), np.full_like(t, 4.0)], axis=1)
    drifted = p_world.copy()
    drifted[:, 0] = (1.0 + c) * t
    yaw = math.radians(30.0)
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    p_ir = (drifted - np.array([5.0, -2.0, 1.0])) @ rz  # R_IR_world = rz^T: rows of rz^T applied
    q_ir = (0.0, 0.0, -math.sin(yaw / 2), math.cos(yaw / 2))  # R_IR_body = Rz(-30 deg)
    identity = (0.0, 0.0, 0.0, 1.0)
    write_tum(os.path.join(work, "groundtruth.tum"), t0 + t, p_world, identity)
    write_tum(os.path.join(work, "trajectory.tum"), t0 + t, p_world, identity)
    write_tum(os.path.join(work, "svio.tum"), t0 + t, p_ir, q_ir)
    write_tum(os.path.join(work, "atm.tum"), t0 + np.array([0.0, 10.0]), p_world[[0, 300]], identity)

    out = subprocess.run([sys.executable, os.path.join(source, "experiments/table5/bound.py"), work],
                         capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"bound.py failed: {out.stderr.strip()}")
    figures = [float(v) for v in re.findall(r"\s(\d+\.\d+) m", out.stdout)]
    first, second = t < 10.0, t >= 10.0
    expected = [
        c * math.sqrt(np.mean(t**2)),                                        # SVIO
        0.0,                                                                 # online
        c * math.sqrt(np.mean(np.where(first, t, t - 10.0) ** 2)),           # re-aligned
        c * math.sqrt((np.sum((t[first] - t[first].mean()) ** 2) +
                       np.sum((t[second] - t[second].mean()) ** 2)) / len(t)),  # bound
    ]
    if len(figures) != 4:
        sys.exit(f"expected four figures, got:\n{out.stdout}")
    # Printed to 1 mm; the made-up data is exact to 1e-9 m.
    for name, got, want in zip(("SVIO", "online", "re-aligned", "bound"), figures, expected):
        if abs(got - want) > 6e-4:
            sys.exit(f"{name}: {got:.4f} m printed, {want:.4f} m expected\n{out.stdout}")

    # A missing file is one line naming it, not a traceback.
    os.remove(os.path.join(work, "atm.tum"))
    bad = subprocess.run([sys.executable, os.path.join(source, "experiments/table5/bound.py"), work],
                         capture_output=True, text=True)
    message = bad.stderr.strip()
    if bad.returncode == 0 or "atm.tum" not in message or "\n" in message:
        sys.exit(f"missing atm.tum: exit {bad.returncode}, stderr {message!r}")
    print("bound.py: figures as in closed form; a missing file is named")


if __name__ == "__main__":
    main()
