#!/usr/bin/python3
"""Plots of a fusion run in the style of the paper's Figs. 12 and 13:
trajectories against the ground truth (top view and height) with the tag
fixes, and the APE of the odometry and the fused trajectory over time.

usage: plot_fusion.py --flight DIR (gt.tum, odom.tum, atm.tum) --fusion DIR
       (trajectory.tum, online.tum)  -> DIR/trajectories.png, DIR/ape.png
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_tum(path):
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.size == 0:
        return np.zeros((0, 8))
    return data


def quat_to_matrix(qx, qy, qz, qw):
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])


def to_world_at_first_pose(odom, gt):
    """The odometry placed in the world at the first ground-truth pose (evo's origin alignment)."""
    R_gt, R_od = quat_to_matrix(*gt[0, 4:8]), quat_to_matrix(*odom[0, 4:8])
    R = R_gt @ R_od.T
    t = gt[0, 1:4] - R @ odom[0, 1:4]
    out = odom.copy()
    out[:, 1:4] = (R @ odom[:, 1:4].T).T + t
    return out


def ape_over_time(est, gt):
    idx = np.searchsorted(gt[:, 0], est[:, 0]).clip(1, len(gt) - 1)
    nearer = np.where(np.abs(gt[idx - 1, 0] - est[:, 0]) <= np.abs(gt[idx, 0] - est[:, 0]), idx - 1, idx)
    keep = np.abs(gt[nearer, 0] - est[:, 0]) <= 0.01
    return est[keep, 0], np.linalg.norm(est[keep, 1:4] - gt[nearer[keep], 1:4], axis=1)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--flight", required=True)
    parser.add_argument("--fusion", required=True)
    args = parser.parse_args()
    try:
        gt = read_tum(os.path.join(args.flight, "gt.tum"))
        odom = to_world_at_first_pose(read_tum(os.path.join(args.flight, "odom.tum")), gt)
        fixes = read_tum(os.path.join(args.flight, "atm.tum"))
        fused = read_tum(os.path.join(args.fusion, "trajectory.tum"))
        online = read_tum(os.path.join(args.fusion, "online.tum"))
    except OSError as e:
        print(f"plot_fusion.py: error: {e}", file=sys.stderr)
        return 1
    t0 = gt[0, 0]

    fig, (top, side) = plt.subplots(2, 1, figsize=(11, 8), gridspec_kw={"height_ratios": [3, 1]})
    for data, label, style in [(gt, "ground truth", "k-"), (odom, "SVIO (odometry)", "C3-"),
                               (online, "FMC-SVIL online", "C0-"), (fused, "FMC-SVIL smoothed", "C2--")]:
        top.plot(data[:, 1], data[:, 2], style, lw=1.2, label=label)
        side.plot(data[:, 0] - t0, data[:, 3], style, lw=1.0)
    if len(fixes):
        top.plot(fixes[:, 1], fixes[:, 2], "m^", ms=5, label="tag fixes (ATM)")
    top.set_xlabel("x (m)")
    top.set_ylabel("y (m)")
    top.set_aspect("equal", adjustable="datalim")
    top.legend(loc="best", fontsize=8)
    top.set_title("Estimated trajectories against the ground truth (cf. Fig. 12)")
    side.set_xlabel("time (s)")
    side.set_ylabel("z (m)")
    fig.tight_layout()
    out_traj = os.path.join(args.fusion, "trajectories.png")
    fig.savefig(out_traj, dpi=120)

    fig, ax = plt.subplots(figsize=(11, 4))
    for data, label, color in [(odom, "SVIO", "C3"), (online, "FMC-SVIL online", "C0"),
                               (fused, "FMC-SVIL smoothed", "C2")]:
        t, e = ape_over_time(data, gt)
        ax.plot(t - t0, e, color=color, lw=1.2, label=f"{label} (RMSE {np.sqrt(np.mean(e ** 2)):.3f} m)")
    for t in fixes[:, 0]:
        ax.axvline(t - t0, color="m", alpha=0.08)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("APE (m)")
    ax.set_title("Absolute position error (cf. Fig. 13); magenta: tag fixes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out_ape = os.path.join(args.fusion, "ape.png")
    fig.savefig(out_ape, dpi=120)
    print(f"wrote {out_traj}, {out_ape}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
