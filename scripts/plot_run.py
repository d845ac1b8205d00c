#!/usr/bin/python3
"""Plots of an `fmc-svil run` output directory, in the style of the paper:

  DIR/fig12_trajectories.png  3D trajectories (FMC-SVIL, SVIO aligned at its
                              first pose, ground truth) with the tag fixes
  DIR/fig13_ape.png           the APE along the trajectory as a colour map
                              (top view), FMC-SVIL and SVIO side by side
  DIR/fig19_resources.png     CPU and memory of the run over time

usage: plot_run.py DIR [DIR ...]   (each holds trajectory.tum, svio.tum,
       atm.tum, groundtruth.tum, resources.csv; missing ones are skipped)
"""
import argparse
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_tum(path):
    if not os.path.exists(path):
        return None
    data = np.loadtxt(path, comments="#", ndmin=2)
    return data if data.size else None


def quat_to_matrix(q):
    qx, qy, qz, qw = q
    return np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])


def positions_at(reference, stamps):
    """Reference positions interpolated at the stamps (inside its span)."""
    inside = (stamps >= reference[0, 0]) & (stamps <= reference[-1, 0])
    p = np.stack([np.interp(stamps, reference[:, 0], reference[:, i]) for i in (1, 2, 3)], 1)
    return p, inside


def align_first_pose(estimate, truth):
    """SVIO in the world frame the paper's way: its first pose put on the truth's."""
    i = min(np.searchsorted(truth[:, 0], estimate[0, 0]), len(truth) - 1)
    R = quat_to_matrix(truth[i, 4:8]) @ quat_to_matrix(estimate[0, 4:8]).T
    p0, _ = positions_at(truth, estimate[:1, 0])
    out = estimate.copy()
    out[:, 1:4] = (R @ (estimate[:, 1:4] - estimate[0, 1:4]).T).T + p0[0]
    return out


def ape(estimate, truth):
    p, inside = positions_at(truth, estimate[:, 0])
    return np.linalg.norm(estimate[:, 1:4] - p, axis=1), inside


def plot_trajectories(out, truth, fused, svio, fixes):
    fig = plt.figure(figsize=(10, 6.5))
    ax = fig.add_subplot(111, projection="3d")
    if truth is not None:
        ax.plot(truth[:, 1], truth[:, 2], truth[:, 3], "k-", lw=1.2, label="ground truth")
    if svio is not None:
        ax.plot(svio[:, 1], svio[:, 2], svio[:, 3], "-", color="tab:orange", lw=1,
                label="SVIO (aligned at first pose)")
    if fused is not None:
        ax.plot(fused[:, 1], fused[:, 2], fused[:, 3], "-", color="tab:blue", lw=1.2,
                label="FMC-SVIL")
    if fixes is not None:
        ax.scatter(fixes[:, 1], fixes[:, 2], fixes[:, 3], s=10, c="tab:red", marker="^",
                   label=f"tag fixes ({len(fixes)})")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("Trajectories (cf. paper Fig. 12)")
    ax.legend(loc="upper left", fontsize=8)
    if truth is not None:
        ax.set_box_aspect((max(np.ptp(truth[:, 1]), 1), max(np.ptp(truth[:, 2]), 1),
                           max(np.ptp(truth[:, 3]), 1)))
    fig.tight_layout()
    path = os.path.join(out, "fig12_trajectories.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_ape(out, truth, runs):
    runs = [(name, est) for name, est in runs if est is not None]
    if truth is None or not runs:
        return None
    errors = []
    for _, est in runs:
        e, inside = ape(est, truth)
        errors.append((est[inside], e[inside]))
    vmax = max(float(np.percentile(e, 99)) for _, e in errors if len(e)) or 1.0
    fig, axes = plt.subplots(1, len(runs), figsize=(6.5 * len(runs), 5), squeeze=False)
    for ax, (name, _), (est, e) in zip(axes[0], runs, errors):
        ax.plot(truth[:, 1], truth[:, 2], "-", color="0.8", lw=3, zorder=0)
        sc = ax.scatter(est[:, 1], est[:, 2], c=e, s=4, cmap="jet", vmin=0, vmax=vmax)
        rmse = float(np.sqrt(np.mean(e ** 2))) if len(e) else float("nan")
        ax.set_title(f"{name}: APE RMSE {rmse:.3f} m, max {e.max():.3f} m")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_aspect("equal", adjustable="datalim")
        fig.colorbar(sc, ax=ax, label="APE (m)")
    fig.suptitle("APE along the trajectory (cf. paper Fig. 13)")
    fig.tight_layout()
    path = os.path.join(out, "fig13_ape.png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_resources(out):
    path = os.path.join(out, "resources.csv")
    if not os.path.exists(path):
        return None
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.size == 0:
        return None
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    a.plot(data[:, 0], data[:, 1], color="tab:blue", lw=0.8)
    a.set_ylabel("CPU (% of one core)")
    a.axhline(np.mean(data[:, 1]), color="tab:blue", ls="--", lw=0.8,
              label=f"mean {np.mean(data[:, 1]):.0f} %")
    a.legend(loc="lower right", fontsize=8)
    b.plot(data[:, 0], data[:, 2], color="tab:green", lw=0.8)
    b.set_ylabel("resident memory (MiB)")
    b.set_xlabel("wall time (s)")
    a.set_title("CPU and memory of the run (cf. paper Fig. 19)")
    fig.tight_layout()
    out_path = os.path.join(out, "fig19_resources.png")
    fig.savefig(out_path, dpi=120)
    plt.close(fig)
    return out_path


def plot_run(directory):
    if not os.path.isdir(directory):
        sys.exit(f"plot_run.py: {directory}: not a directory")
    truth = read_tum(os.path.join(directory, "groundtruth.tum"))
    fused = read_tum(os.path.join(directory, "trajectory.tum"))
    svio = read_tum(os.path.join(directory, "svio.tum"))
    fixes = read_tum(os.path.join(directory, "atm.tum"))
    if svio is not None and truth is not None:
        svio = align_first_pose(svio, truth)
    written = [plot_trajectories(directory, truth, fused, svio, fixes),
               plot_ape(directory, truth, [("FMC-SVIL", fused), ("SVIO", svio)]),
               plot_resources(directory)]
    for path in written:
        if path:
            print(f"wrote {path}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dirs", nargs="+", metavar="DIR", help="fmc-svil run output directory")
    for directory in parser.parse_args().dirs:
        plot_run(directory)


if __name__ == "__main__":
    main()
