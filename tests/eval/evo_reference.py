#!/usr/bin/python3
"""An independent numpy transcription of evo's APE/RPE pipeline (evo.core.sync,
evo.core.geometry.umeyama_alignment, evo.core.metrics), used to check
`fmc-svil eval` on real trajectories. evo itself is not packaged for Debian;
this follows its source line by line (float-second stamps, argmin association,
Umeyama on positions, numpy statistics).

usage: evo_reference.py GT EST ALIGN   -> prints a JSON object like `fmc-svil eval --json`
"""
import json
import sys

import numpy as np


def read_trajectory(path):
    if path.endswith(".csv"):
        mat = np.loadtxt(path, delimiter=",", comments="#")
        stamps = mat[:, 0] / 1e9
        xyz = mat[:, 1:4]
        quat_wxyz = mat[:, 4:8]
    else:
        mat = np.loadtxt(path, comments="#")
        stamps = mat[:, 0]
        xyz = mat[:, 1:4]
        quat_wxyz = np.roll(mat[:, 4:8], 1, axis=1)
    quat_wxyz = quat_wxyz / np.linalg.norm(quat_wxyz, axis=1)[:, None]
    return stamps, xyz, quat_wxyz


def quat_to_matrix(q):
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def se3_matrices(xyz, quat):
    out = []
    for p, q in zip(xyz, quat):
        T = np.eye(4)
        T[:3, :3] = quat_to_matrix(q)
        T[:3, 3] = p
        out.append(T)
    return out


def matching_time_indices(stamps_1, stamps_2, max_diff=0.01):
    idx_1, idx_2 = [], []
    for index_1, stamp_1 in enumerate(stamps_1):
        diffs = np.abs(stamps_2 - stamp_1)
        index_2 = int(np.argmin(diffs))
        if diffs[index_2] <= max_diff:
            idx_1.append(index_1)
            idx_2.append(index_2)
    return idx_1, idx_2


def umeyama_alignment(x, y, with_scale=False):
    m, n = x.shape
    mean_x = x.mean(axis=1)
    mean_y = y.mean(axis=1)
    sigma_x = 1.0 / n * (np.linalg.norm(x - mean_x[:, np.newaxis]) ** 2)
    outer_sum = np.zeros((m, m))
    for i in range(n):
        outer_sum += np.outer((y[:, i] - mean_y), (x[:, i] - mean_x))
    cov_xy = np.multiply(1.0 / n, outer_sum)
    u, d, v = np.linalg.svd(cov_xy)
    s = np.eye(m)
    if np.linalg.det(u) * np.linalg.det(v) < 0.0:
        s[m - 1, m - 1] = -1
    r = u.dot(s).dot(v)
    c = 1 / sigma_x * np.trace(np.diag(d).dot(s)) if with_scale else 1.0
    t = mean_y - np.multiply(c, r.dot(mean_x))
    return r, t, c


def stats(error):
    error = np.asarray(error)
    return {
        "rmse": float(np.sqrt(np.dot(error, error) / len(error))),
        "mean": float(np.mean(error)),
        "median": float(np.median(error)),
        "std": float(np.std(error)),
        "min": float(np.min(error)),
        "max": float(np.max(error)),
    }


def main():
    gt_path, est_path, align = sys.argv[1], sys.argv[2], sys.argv[3]
    max_diff = 0.01
    ref_t, ref_xyz, ref_q = read_trajectory(gt_path)
    est_t, est_xyz, est_q = read_trajectory(est_path)
    # evo.core.sync.associate_trajectories(traj_ref, traj_est)
    snd_longer = len(est_t) > len(ref_t)
    if snd_longer:
        i_short, i_long = matching_time_indices(ref_t, est_t, max_diff)
        ref_idx, est_idx = i_short, i_long
    else:
        i_short, i_long = matching_time_indices(est_t, ref_t, max_diff)
        ref_idx, est_idx = i_long, i_short
    ref_xyz, ref_q = ref_xyz[ref_idx], ref_q[ref_idx]
    est_xyz, est_q = est_xyz[est_idx], est_q[est_idx]
    ref_T = se3_matrices(ref_xyz, ref_q)
    est_T = se3_matrices(est_xyz, est_q)
    if align in ("se3", "sim3"):
        r, t, c = umeyama_alignment(est_xyz.T, ref_xyz.T, align == "sim3")
        A = np.eye(4)
        A[:3, :3] = r
        A[:3, 3] = t
        scaled = []
        for T in est_T:
            T = T.copy()
            T[:3, 3] *= c
            scaled.append(A @ T)
        est_T = scaled
    elif align == "origin":
        to_origin = ref_T[0] @ np.linalg.inv(est_T[0])
        est_T = [to_origin @ T for T in est_T]
    ape = [np.linalg.norm(E[:3, 3] - R[:3, 3]) for E, R in zip(est_T, ref_T)]
    ids = list(range(0, len(ref_T), 1))
    rpe = []
    for i, j in zip(ids, ids[1:]):
        q_rel = np.linalg.inv(ref_T[i]) @ ref_T[j]
        p_rel = np.linalg.inv(est_T[i]) @ est_T[j]
        rpe.append(np.linalg.norm((np.linalg.inv(q_rel) @ p_rel)[:3, 3]))
    print(json.dumps({"ape": stats(ape), "rpe": stats(rpe), "pairs": len(ape)}))


if __name__ == "__main__":
    main()
