#!/usr/bin/python3
"""7-Scenes' second pseudo ground truth as a TUM trajectory of the depth camera.

Brachmann et al., "On the Limits of Pseudo Ground Truth in Visual Camera Re-localisation"
(ICCV 2021; github.com/tsattler/visloc_pseudo_gt_limitations, pgt/) publish, for every 7-Scenes
image, an SfM (COLMAP) pose besides the original KinectFusion ("D-SLAM") one, both for the
*colour* camera, as "rgb_file qw qx qy qz tx ty tz f" lines (world to camera, COLMAP's
convention). The dataset's own frame-XXXXXX.pose.txt are the *depth* camera's poses (camera to
world), which is what `rgbd_log fuse --trajectory` estimates. The fixed colour-to-depth transform
E (T_colour = T_depth · E) is recovered from the dataset's poses and the D-SLAM file, checked to
be constant, and applied to the SfM poses. Output: "t tx ty tz qx qy qz qw" with t = frame / 30,
the timestamps `rgbd_log fuse --trajectory` writes, to be scored with `rgbd_log ate`.

  scripts/7scenes-pgt-to-tum.py --dataset DIR --seq seq-01 --dslam redkitchen_train.txt \\
      --sfm redkitchen_train.txt --out sfm.tum [--dslam-out dslam.tum]

Standard library only (Debian's /usr/bin/python3). The transform arithmetic here is plain 4x4
algebra; the alignment and the error statistics are rgbd_log's (one place for them).
"""
import argparse
import math
import os
import sys


def quaternion_to_matrix(qw, qx, qy, qz):
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
    return [[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]]


def matrix_to_quaternion(r):
    """(qw, qx, qy, qz) of a rotation matrix (Shepperd's method: the largest pivot)."""
    trace = r[0][0] + r[1][1] + r[2][2]
    if trace > 0:
        s = 2 * math.sqrt(trace + 1)
        return (s / 4, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s)
    i = max(range(3), key=lambda k: r[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * math.sqrt(1 + r[i][i] - r[j][j] - r[k][k])
    q = [0.0, 0.0, 0.0]
    q[i] = s / 4
    q[j] = (r[j][i] + r[i][j]) / s
    q[k] = (r[k][i] + r[i][k]) / s
    return ((r[k][j] - r[j][k]) / s, q[0], q[1], q[2])


def rigid(r, t):
    return [r[0] + [t[0]], r[1] + [t[1]], r[2] + [t[2]], [0.0, 0.0, 0.0, 1.0]]


def compose(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def invert(T):
    r = [[T[j][i] for j in range(3)] for i in range(3)]
    t = [T[i][3] for i in range(3)]
    return rigid(r, [-sum(r[i][k] * t[k] for k in range(3)) for i in range(3)])


def read_pgt(path, seq):
    """{frame: camera-to-world 4x4} of one sequence of a pGT file."""
    poses = {}
    with open(path) as f:
        for line_number, line in enumerate(f, 1):
            parts = line.split()
            if not parts or not parts[0].startswith(seq + "/"):
                continue
            try:
                frame = int(parts[0].split("frame-")[1].split(".")[0])
                qw, qx, qy, qz, tx, ty, tz = map(float, parts[1:8])
            except (IndexError, ValueError):
                sys.exit(f"{path}:{line_number}: not 'rgb_file qw qx qy qz tx ty tz f'")
            poses[frame] = invert(rigid(quaternion_to_matrix(qw, qx, qy, qz), [tx, ty, tz]))
    if not poses:
        sys.exit(f"{path}: no line of sequence {seq}")
    return poses


def read_dataset_pose(path):
    try:
        with open(path) as f:
            rows = [list(map(float, line.split())) for line in f if line.strip()]
    except (OSError, ValueError) as e:
        sys.exit(f"{path}: {e}")
    if len(rows) != 4 or any(len(r) != 4 for r in rows):
        sys.exit(f"{path}: not a 4x4 matrix")
    return rows


def write_tum(path, poses):
    with open(path, "w") as f:
        for frame in sorted(poses):
            T = poses[frame]
            qw, qx, qy, qz = matrix_to_quaternion([row[:3] for row in T[:3]])
            f.write("%.6f %.6f %.6f %.6f %.6f %.6f %.6f %.6f\n" %
                    (frame / 30.0, T[0][3], T[1][3], T[2][3], qx, qy, qz, qw))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--dataset", required=True, help="7-Scenes folder with frame-XXXXXX.pose.txt")
    p.add_argument("--seq", required=True, help="sequence whose frames the folder holds, e.g. seq-01")
    p.add_argument("--dslam", required=True, help="pgt/dslam/7scenes/<scene>_<split>.txt")
    p.add_argument("--sfm", required=True, help="pgt/sfm/7scenes/<scene>_<split>.txt")
    p.add_argument("--out", required=True, help="SfM poses of the depth camera, TUM format")
    p.add_argument("--dslam-out", help="also the dataset's own poses, TUM format")
    a = p.parse_args()
    dslam, sfm = read_pgt(a.dslam, a.seq), read_pgt(a.sfm, a.seq)
    depth = {}
    for frame in sorted(set(dslam) & set(sfm)):
        path = os.path.join(a.dataset, "frame-%06d.pose.txt" % frame)
        if os.path.exists(path):
            depth[frame] = read_dataset_pose(path)
    if not depth:
        sys.exit(f"{a.dataset}: no frame-XXXXXX.pose.txt of the frames in {a.dslam}")
    # E from the first frame; every other frame must give the same within a millimetre, or the
    # folder is not this sequence.
    first = min(depth)
    E = compose(invert(depth[first]), dslam[first])
    worst = 0.0
    for frame, T in depth.items():
        e = compose(invert(T), dslam[frame])
        worst = max(worst, math.dist([e[i][3] for i in range(3)], [E[i][3] for i in range(3)]))
    if worst > 1e-3:
        sys.exit(f"{a.dataset} and {a.dslam} ({a.seq}) do not differ by one fixed transform "
                 f"(spread {100 * worst:.2f} cm): another sequence?")
    print(f"{len(depth)} frames; colour camera at ({', '.join('%.2f' % (100 * E[i][3]) for i in range(3))})"
          f" cm in the depth camera's frame (spread {1000 * worst:.3f} mm)")
    E_inv = invert(E)
    write_tum(a.out, {f: compose(sfm[f], E_inv) for f in depth})
    if a.dslam_out:
        write_tum(a.dslam_out, depth)


if __name__ == "__main__":
    main()
