#!/usr/bin/python3
"""How far any fusion of the form "T_world_IR x SVIO, T_world_IR constant between fixes"
can bring a run's APE, from the run's own logs and ground truth.

usage: bound.py RUN_DIR...   (each: svio.tum, atm.tum, trajectory.tum, groundtruth.tum)

Between two tag fixes the online output of the paper's fusion (Sec. 3.4) is SVIO carried
into the world frame by the latest T_world_IR; only a fix changes it. So, on each gap
between consecutive fixes, no such estimator can beat the yaw + translation that fits
SVIO to the ground truth over that very gap (SVIO's IR frame is gravity aligned). That fit
looks into the future and is a lower bound on the online error; it is printed beside SVIO
(aligned at its first pose, the paper's way) and the run's online trajectory. A second,
causal figure re-aligns SVIO (full pose) to the ground truth at each fix: perfect fixes
and no lag, but the heading read off one instant.
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts"))
from plot_run import quat_to_matrix  # noqa: E402


def load_tum(path):
    try:
        data = np.loadtxt(path, ndmin=2)
    except (OSError, ValueError) as e:
        sys.exit(f"{path}: cannot read a TUM trajectory ({e})")
    if data.shape[0] == 0 or data.shape[1] != 8:
        sys.exit(f"{path}: expected rows of 8 columns (t x y z qx qy qz qw)")
    return data


def rmse(errors):
    return float(np.sqrt(np.mean(np.square(errors))))


def associate(t_from, t_to, max_gap=0.01):
    """Index into t_to nearest to each t_from, and which are within max_gap."""
    i = np.clip(np.searchsorted(t_to, t_from), 1, len(t_to) - 1)
    i = np.where(np.abs(t_to[i - 1] - t_from) < np.abs(t_to[i] - t_from), i - 1, i)
    return i, np.abs(t_to[i] - t_from) <= max_gap


def yaw_fit_residuals(x, y):
    """Residuals of the best rotation about z plus translation taking points x onto y."""
    xc, yc = x.mean(axis=0), y.mean(axis=0)
    a, b = x[:, :2] - xc[:2], y[:, :2] - yc[:2]
    yaw = np.arctan2(np.sum(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]), np.sum(a * b))
    c, s = np.cos(yaw), np.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (x - xc) @ rz.T + yc - y


def bound(run):
    gt = load_tum(os.path.join(run, "groundtruth.tum"))
    svio = load_tum(os.path.join(run, "svio.tum"))
    online = load_tum(os.path.join(run, "trajectory.tum"))
    fixes = load_tum(os.path.join(run, "atm.tum"))[:, 0]
    ig, ok = associate(svio[:, 0], gt[:, 0])
    t, p_ir, p_gt = svio[ok, 0], svio[ok, 1:4], gt[ig[ok], 1:4]
    q_ir, q_gt = svio[ok, 4:8], gt[ig[ok], 4:8]

    def world_from_ir(k):
        r = quat_to_matrix(q_gt[k]) @ quat_to_matrix(q_ir[k]).T
        return r, p_gt[k] - r @ p_ir[k]

    r0, p0 = world_from_ir(0)
    svio_errors = np.linalg.norm(p_ir @ r0.T + p0 - p_gt, axis=1)
    io, ok_online = associate(online[:, 0], gt[:, 0])
    online_errors = np.linalg.norm(online[ok_online, 1:4] - gt[io[ok_online], 1:4], axis=1)

    # Causal: re-aligned at the pose nearest each fix.
    realigned = np.empty(len(t))
    at_fix = np.searchsorted(fixes, t, side="right") - 1  # the last fix at or before t
    r, p = r0, p0
    current = -1
    for k in range(len(t)):
        if at_fix[k] != current:
            current = at_fix[k]
            r, p = world_from_ir(min(np.searchsorted(t, fixes[current]), len(t) - 1))
        realigned[k] = np.linalg.norm(r @ p_ir[k] + p - p_gt[k])

    # Future-looking: the best constant yaw + translation over each gap between fixes.
    squared, count = 0.0, 0
    for gap in np.unique(at_fix):
        m = at_fix == gap
        if m.sum() < 3:
            continue
        squared += np.sum(yaw_fit_residuals(p_ir[m], p_gt[m]) ** 2)
        count += int(m.sum())
    best = np.sqrt(squared / count)
    s = rmse(svio_errors)
    print(f"{run}: {len(fixes)} fixes")
    print(f"  SVIO (aligned at its first pose)          {s:.3f} m")
    print(f"  online (trajectory.tum)                   {rmse(online_errors):.3f} m ({rmse(online_errors) / s:.2f} of SVIO)")
    print(f"  SVIO re-aligned at each fix (causal)      {rmse(realigned):.3f} m ({rmse(realigned) / s:.2f})")
    print(f"  best T_world_IR per gap (lower bound)     {best:.3f} m ({best / s:.2f})")


def main():
    if len(sys.argv) < 2 or sys.argv[1] in ("-h", "--help"):
        sys.exit(__doc__)
    for run in sys.argv[1:]:
        bound(run)


if __name__ == "__main__":
    main()
