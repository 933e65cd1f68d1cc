#!/usr/bin/env python3
"""The paper's vq selection in numpy + scikit-learn: the baseline of issue 18's last target.

What a Python user would write for the same selection and solve that `handeye calibrate` does:
all N(N-1)/2 relative motions, the eye side's rotation angles kept within (θt, 180° - θt), the
rotation axes flipped onto z >= 0, scikit-learn's KMeans (Lloyd, k-means++ seeding, one
initialisation) in place of LBG, the real motion nearest each centre, and Daniilidis' dual
quaternion solve. handeye does more on top (the consistency filter, the final fit over all
frames, the Table 1 evaluation, the coverage report), so the comparison favours this script.

Set up once, outside the project (not a dependency of anything in it):

    python3 -m venv /tmp/venv-sk && /tmp/venv-sk/bin/pip install numpy scipy scikit-learn

Run, on TUM files with base_from_gripper hand poses and camera_from_target eye poses:

    /tmp/venv-sk/bin/python scripts/sklearn-baseline.py \
        --hand sample_data/synth270/hand.tum --eye sample_data/synth270/eye.tum \
        --codebook 600 --truth sample_data/synth270/truth.json

It prints X, its error against the truth when given, and the time of each step; time the whole
process with hyperfine against `handeye calibrate` (docs/PERFORMANCE.md says how).
"""

import argparse
import json
import sys
import time

T0 = time.perf_counter()
import numpy as np  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402
from sklearn.cluster import KMeans  # noqa: E402
from sklearn.metrics import pairwise_distances_argmin  # noqa: E402

IMPORTED = time.perf_counter()


def read_tum(path):
    """Rotation matrices and translations of a TUM file (timestamp tx ty tz qx qy qz qw)."""
    rows = np.loadtxt(path, comments="#", ndmin=2)
    if rows.shape[1] == 8:
        rows = rows[:, 1:]
    if rows.shape[1] != 7:
        sys.exit(f"{path}: expected 7 or 8 columns, found {rows.shape[1]}")
    return Rotation.from_quat(rows[:, 3:7]).as_matrix(), rows[:, 0:3]


def relative(rot, trans, i, j, hand):
    """A = gripper_j_from_gripper_i from base_from_gripper, or B = camera_j_from_camera_i
    from camera_from_target, for all pairs (i, j) at once."""
    if hand:
        # inv(H_j) H_i
        rot_j_t = np.transpose(rot[j], (0, 2, 1))
        r = rot_j_t @ rot[i]
        t = np.einsum("nab,nb->na", rot_j_t, trans[i] - trans[j])
    else:
        # E_j inv(E_i)
        r = rot[j] @ np.transpose(rot[i], (0, 2, 1))
        t = trans[j] - np.einsum("nab,nb->na", r, trans[i])
    return r, t


def quat_wxyz(r):
    q = Rotation.from_matrix(r).as_quat()  # xyzw
    return np.concatenate([q[:, 3:4], q[:, 0:3]], axis=1)


def qmul(p, q):
    pw, px, py, pz = p.T
    qw, qx, qy, qz = q.T
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=1,
    )


def dual(r, t):
    """Unit dual quaternions (real, dual) of rotations r and translations t."""
    real = quat_wxyz(r)
    pure = np.concatenate([np.zeros((len(t), 1)), t], axis=1)
    return real, 0.5 * qmul(pure, real)


def skew(v):
    z = np.zeros(len(v))
    x, y, w = v.T
    return np.stack(
        [np.stack([z, -w, y], 1), np.stack([w, z, -x], 1), np.stack([-y, x, z], 1)], 1
    )


def daniilidis(ra, ta, rb, tb):
    """X = gripper_from_camera of A X = X B by Daniilidis (1999)."""
    qa, qa_d = dual(ra, ta)
    qb, qb_d = dual(rb, tb)
    # Equal scalar signs, as the screw congruence needs.
    sign = np.where(qa[:, 0] * qb[:, 0] < 0, -1.0, 1.0)[:, None]
    qb, qb_d = qb * sign, qb_d * sign
    a, b, a_d, b_d = qa[:, 1:], qb[:, 1:], qa_d[:, 1:], qb_d[:, 1:]
    n = len(a)
    s = np.zeros((n, 6, 8))
    s[:, 0:3, 0] = a - b
    s[:, 0:3, 1:4] = skew(a + b)
    s[:, 3:6, 0] = a_d - b_d
    s[:, 3:6, 1:4] = skew(a_d + b_d)
    s[:, 3:6, 4] = a - b
    s[:, 3:6, 5:8] = skew(a + b)
    _, _, vt = np.linalg.svd(s.reshape(6 * n, 8), full_matrices=False)
    v7, v8 = vt[6], vt[7]
    u1, v1, u2, v2 = v7[:4], v7[4:], v8[:4], v8[4:]
    roots = np.roots([u1 @ v1, u1 @ v2 + u2 @ v1, u2 @ v2]).real
    values = [x * x * (u1 @ u1) + 2 * x * (u1 @ u2) + u2 @ u2 for x in roots]
    best = int(np.argmax(values))
    l2 = np.sqrt(1.0 / values[best])
    l1 = roots[best] * l2
    q = l1 * v7 + l2 * v8
    real, dual_part = q[:4], q[4:]
    conj = real * np.array([1.0, -1.0, -1.0, -1.0])
    t = 2.0 * qmul(dual_part[None], conj[None])[0, 1:]
    rot = Rotation.from_quat([real[1], real[2], real[3], real[0]]).as_matrix()
    return rot, t


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hand", required=True)
    p.add_argument("--eye", required=True)
    p.add_argument("--codebook", type=int, default=500)
    p.add_argument("--theta-t", type=float, default=15.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--truth")
    args = p.parse_args()
    steps = []

    def step(name, since):
        now = time.perf_counter()
        steps.append((name, now - since))
        return now

    t = time.perf_counter()
    hand_r, hand_t = read_tum(args.hand)
    eye_r, eye_t = read_tum(args.eye)
    if len(hand_r) != len(eye_r):
        sys.exit("hand and eye hold different numbers of poses")
    t = step("read", t)
    i, j = np.triu_indices(len(hand_r), k=1)
    rb, tb = relative(eye_r, eye_t, i, j, hand=False)
    qb = quat_wxyz(rb)
    angle = np.degrees(2.0 * np.arccos(np.clip(np.abs(qb[:, 0]), 0.0, 1.0)))
    t = step(f"all {len(i)} relative motions (eye side)", t)
    keep = np.nonzero((angle > args.theta_t) & (angle < 180.0 - args.theta_t))[0]
    axes = qb[keep, 1:] * np.sign(qb[keep, 0:1] + (qb[keep, 0:1] == 0))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    axes[axes[:, 2] < 0] *= -1.0
    t = step(f"pre-selection: {len(keep)} kept, axes flipped", t)
    k = min(args.codebook, len(keep))
    km = KMeans(n_clusters=k, n_init=1, random_state=args.seed).fit(axes)
    nearest = np.unique(pairwise_distances_argmin(km.cluster_centers_, axes))
    chosen = keep[nearest]
    t = step(f"KMeans k={k} ({km.n_iter_} iterations), {len(chosen)} nearest motions", t)
    ra, ta = relative(hand_r, hand_t, i[chosen], j[chosen], hand=True)
    rot, trans = daniilidis(ra, ta, rb[chosen], tb[chosen])
    t = step("Daniilidis", t)
    print("gripper_from_camera rotation:\n", rot)
    print("gripper_from_camera translation:", trans)
    if args.truth:
        with open(args.truth) as f:
            truth = np.array(json.load(f)["gripper_from_camera"]["matrix"])
        err = Rotation.from_matrix(truth[:3, :3].T @ rot).magnitude()
        print(
            f"error against the truth: rotation {np.degrees(err):.4f} deg, "
            f"translation {np.linalg.norm(trans - truth[:3, 3]):.4f}"
        )
    print(f"imports: {IMPORTED - T0:.3f} s")
    for name, seconds in steps:
        print(f"{name}: {seconds:.3f} s")
    print(f"computation in all: {sum(s for _, s in steps):.3f} s")


if __name__ == "__main__":
    main()
