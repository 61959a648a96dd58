#!/usr/bin/python3
"""A rig's whole calibration, side by side with mrcal's multi-camera solve, from the same corners
(docs/performance.md, "A rig beside mrcal").

    /usr/bin/python3 bench/rig_speed.py RIG.csv WxH [--orthocal BIN] [--repeats N]

    /usr/bin/python3 bench/rig_speed.py simulate

RIG.csv is one corners CSV of every camera (docs/formats.md: camera, image, board_x, board_y,
board_z, pixel_x, pixel_y, ...): a moment per image name, shared by the cameras. Times, each the
fastest of N runs (3), one after another on this machine:
  * orthocal: `orthocal calibrate RIG.csv --image-size WxH -o rig.json`, the process from reading
    the corners to writing the rig (each camera alone, the joint refinement, the covariance, each
    camera's model again);
  * mrcal (Debian's python3-mrcal): one mrcal.optimize of every camera's LENSMODEL_OPENCV8
    intrinsics, the extrinsics and a board pose per moment, in mrcal's board mode (the aprilgrid's
    corners as the nodes they occupy of a regular grid, the others marked missing), seeded from
    OpenCV's rational fit of each camera alone and one shared moment, whose time is not counted;
  * OpenCV (python3-opencv): cv2.stereoCalibrate with the rational model and the intrinsics
    refined, from the same seeds.
Prints each one's time, the ratio to orthocal's, and the baseline and rotation it finds.
`simulate` makes a seeded chessboard rig (two Brown lenses 0.110 m and 1 degree apart, 30
moments, 0.1 px noise), mrcal's own kind of board; an aprilgrid's corners are the nodes they
occupy of a finer regular grid (a tenth of a tag for Kalibr's), most of it missing, which mrcal
walks in full.
"""

import argparse
import csv
import os
import shutil
import subprocess
import tempfile
import time

import cv2
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def read_rig(path):
    """cameras in order of appearance; {camera: {moment: [(board xyz, pixel uv)]}}"""
    cams = {}
    order = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            c = row["camera"]
            if c not in cams:
                cams[c] = {}
                order.append(c)
            moment = os.path.splitext(os.path.basename(row.get("pose") or row["image"]))[0]
            cams[c].setdefault(moment, []).append(
                ([float(row["board_x"]), float(row["board_y"]), float(row["board_z"])],
                 [float(row["pixel_x"]), float(row["pixel_y"])]))
    return order, cams


def fastest(repeats, run):
    best, result = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - t0)
    return best, result


def grid_step(values):
    """The regular grid's step on which every board coordinate lies."""
    v = np.unique(np.round(values, 9))
    d = np.min(np.diff(v))
    for k in range(1, 50):
        step = d / k
        if np.all(np.abs(v / step - np.round(v / step)) < 1e-6):
            return step
    raise SystemExit("the board's corners lie on no regular grid mrcal's board mode can hold")


def seed_camera(views, size):
    obj = [np.array([b for b, _ in v], np.float32) for v in views]
    img = [np.array([p for _, p in v], np.float32).reshape(-1, 1, 2) for v in views]
    w, h = size
    k0 = np.array([[0.6 * w, 0, w / 2], [0, 0.6 * w, h / 2], [0, 0, 1]])
    flags = cv2.CALIB_USE_INTRINSIC_GUESS
    r5 = cv2.calibrateCamera(obj, img, size, k0, np.zeros(5), flags=flags)
    return cv2.calibrateCamera(obj, img, size, r5[1], r5[2], flags=flags | cv2.CALIB_RATIONAL_MODEL), obj, img


def simulate_chessboard_rig(path, moments=30, seed=5):
    """A stereo pair of Brown lenses (0.11 m, 1 degree apart) seeing a 10 x 7 chessboard (0.04 m
    squares) at `moments` seeded poses, 0.1 px of noise: the corners CSV, 752x480."""
    rng = np.random.default_rng(seed)
    w, h = 752, 480
    k = [np.array([[458.7, 0, 367.2], [0, 457.3, 248.4], [0, 0, 1]]),
         np.array([[457.6, 0, 379.9], [0, 456.1, 255.2], [0, 0, 1]])]
    d = [np.array([-0.28, 0.073, 0.0002, 0.00002, 0]), np.array([-0.283, 0.074, -0.0001, -0.00004, 0])]
    r10 = cv2.Rodrigues(np.radians([0.25, 0.95, 0.18]) / np.linalg.norm([0.25, 0.95, 0.18]))[0]
    t10 = -r10 @ np.array([0.110, -0.0004, 0.0006])
    board = np.array([[x * 0.04, y * 0.04, 0.0] for y in range(7) for x in range(10)])
    centre = board.mean(axis=0)
    with open(path, "w") as f:
        f.write("camera,image,board_x,board_y,board_z,pixel_x,pixel_y\n")
        made = 0
        while made < moments:
            tilt = np.radians(rng.uniform(-35, 35, 3) * [1, 1, 0.3])
            r = cv2.Rodrigues(tilt)[0]
            t = np.array([rng.uniform(-0.25, 0.35), rng.uniform(-0.15, 0.15), rng.uniform(0.8, 1.5)]) - r @ centre
            rows = []
            for c, (rc, tc) in enumerate(((np.eye(3), np.zeros(3)), (r10, t10))):
                q, _ = cv2.projectPoints(board, cv2.Rodrigues(rc @ r)[0], rc @ t + tc, k[c], d[c])
                q = q.reshape(-1, 2) + rng.normal(0, 0.1, (len(board), 2))
                inside = (q[:, 0] > 2) & (q[:, 0] < w - 3) & (q[:, 1] > 2) & (q[:, 1] < h - 3)
                if inside.sum() < 0.6 * len(board):
                    break
                rows += ["cam%d,%04d,%.6f,%.6f,0,%.6f,%.6f" % (c, made, b[0], b[1], x, y)
                         for b, (x, y), i in zip(board, q, inside) if i]
            else:
                f.write("\n".join(rows) + "\n")
                made += 1


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("corners", help="a rig's corners CSV, or 'simulate' for a seeded chessboard rig")
    p.add_argument("size", nargs="?", default="752x480", help="the images' size, WxH")
    p.add_argument("--orthocal", default=os.path.join(HERE, "..", "build", "orthocal"))
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    tmpdir = tempfile.TemporaryDirectory()
    a.simulated = a.corners == "simulate"
    if a.simulated:
        a.corners = os.path.join(tmpdir.name, "chessboard_rig.csv")
        simulate_chessboard_rig(a.corners)
    order, cams = read_rig(a.corners)
    assert len(order) == 2, "a pair of cameras"
    shared = sorted(set(cams[order[0]]) & set(cams[order[1]]))
    moments = sorted(set(cams[order[0]]) | set(cams[order[1]]))
    print("%s: cameras %s, %d moments (%d shared), %d corners, %dx%d" % (
        a.corners, ", ".join(order), len(moments), len(shared),
        sum(len(v) for c in order for v in cams[c].values()), w, h))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "rig.json")
        cmd = [a.orthocal, "calibrate", a.corners, "--image-size", a.size, "-o", out]
        t, r = fastest(a.repeats, lambda: subprocess.run(cmd, check=True, capture_output=True, text=True))
        import json
        rig = json.load(open(out))
        cam1 = rig["cameras"][1]
        rows.append(("orthocal calibrate (corners to rig.json)", t, cam1["baseline"], cam1["angle_deg"]))

    # Seeds: each camera alone (OpenCV rational), and the extrinsics from the first shared moment.
    seeds = {}
    t_seed = time.perf_counter()
    for c in order:
        names = sorted(cams[c])
        (rms, k, d, rvecs, tvecs), obj, img = seed_camera([cams[c][m] for m in names], (w, h))
        seeds[c] = dict(k=k, d=d.ravel(), poses={m: (rv, tv) for m, rv, tv in zip(names, rvecs, tvecs)},
                        obj={m: o for m, o in zip(names, obj)}, img={m: i for m, i in zip(names, img)})
    rv0, tv0 = seeds[order[0]]["poses"][shared[0]]
    rv1, tv1 = seeds[order[1]]["poses"][shared[0]]
    r0, r1 = cv2.Rodrigues(rv0)[0], cv2.Rodrigues(rv1)[0]
    r10 = r1 @ r0.T
    t10 = tv1.ravel() - r10 @ tv0.ravel()
    t_seed = time.perf_counter() - t_seed

    # OpenCV's stereoCalibrate on the shared moments, corners matched.
    objs, ia, ib = [], [], []
    for m in shared:
        pa = {tuple(b): q for b, q in cams[order[0]][m]}
        pb = {tuple(b): q for b, q in cams[order[1]][m]}
        common = [b for b in pa if b in pb]
        if len(common) < 6:
            continue
        objs.append(np.array(common, np.float32))
        ia.append(np.array([pa[b] for b in common], np.float32).reshape(-1, 1, 2))
        ib.append(np.array([pb[b] for b in common], np.float32).reshape(-1, 1, 2))
    sa, sb = seeds[order[0]], seeds[order[1]]

    def stereo():
        return cv2.stereoCalibrate(objs, ia, ib, sa["k"].copy(), sa["d"].copy(), sb["k"].copy(), sb["d"].copy(),
                                   (w, h), flags=cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_RATIONAL_MODEL)

    t, s = fastest(a.repeats, stereo)
    rows.append(("OpenCV stereoCalibrate (rational, intrinsics refined)", t, float(np.linalg.norm(s[6])),
                 float(np.degrees(np.linalg.norm(cv2.Rodrigues(s[5])[0])))))

    try:
        import mrcal
    except ImportError:
        rows.append(("mrcal", None, None, None))
        mrcal = None
    if mrcal is not None:
        allb = np.array([b for c in order for v in cams[c].values() for b, _ in v])
        step = grid_step(np.concatenate([allb[:, 0], allb[:, 1]]))
        nx = int(round(allb[:, 0].max() / step)) + 1
        ny = int(round(allb[:, 1].max() / step)) + 1
        frames = []
        for m in moments:
            if m in sa["poses"]:
                rv, tv = sa["poses"][m]
                frames.append(np.concatenate([rv.ravel(), tv.ravel()]))
            else:
                rv, tv = sb["poses"][m]
                rb = cv2.Rodrigues(rv)[0]
                r = r10.T @ rb
                frames.append(np.concatenate([cv2.Rodrigues(r)[0].ravel(), r10.T @ (tv.ravel() - t10)]))
        frames = np.array(frames)
        obs, idx = [], []
        for im, m in enumerate(moments):
            for ic, c in enumerate(order):
                if m not in cams[c]:
                    continue
                grid = np.zeros((ny, nx, 3))
                grid[:, :, 2] = -1.0
                for b, q in cams[c][m]:
                    grid[int(round(b[1] / step)), int(round(b[0] / step))] = [q[0], q[1], 1.0]
                obs.append(grid)
                idx.append([im, ic, ic - 1])
        obs = np.array(obs)
        idx = np.array(idx, dtype=np.int32)
        intr = np.array([[s["k"][0, 0], s["k"][1, 1], s["k"][0, 2], s["k"][1, 2]] + list(s["d"][:8])
                         for s in (sa, sb)])
        ext = np.array([np.concatenate([cv2.Rodrigues(r10)[0].ravel(), t10])])

        def solve():
            i, e, f, o = intr.copy(), ext.copy(), frames.copy(), obs.copy()
            mrcal.optimize(i, e, f, None, o, idx, None, None, lensmodel="LENSMODEL_OPENCV8",
                           imagersizes=np.array([[w, h], [w, h]], dtype=np.int32),
                           calibration_object_spacing=step, do_optimize_intrinsics_core=True,
                           do_optimize_intrinsics_distortions=True, do_optimize_extrinsics=True,
                           do_optimize_frames=True, do_apply_outlier_rejection=False,
                           do_apply_regularization=True, do_optimize_calobject_warp=False,
                           verbose=False)
            return e

        t, e = fastest(a.repeats, solve)
        rows.append(("mrcal optimize, 2 cameras LENSMODEL_OPENCV8", t, float(np.linalg.norm(e[0, 3:])),
                     float(np.degrees(np.linalg.norm(e[0, :3])))))
        rows.append(("the same with its seeds (OpenCV rational per camera)", t + t_seed,
                     float(np.linalg.norm(e[0, 3:])), float(np.degrees(np.linalg.norm(e[0, :3])))))
    if a.simulated and shutil.which("mrcal-calibrate-cameras"):
        # mrcal's own tool, as its users run it, from the same corners: its own seed (--focal), its
        # solves, its outlier rejection, and writing its models.
        vnl = os.path.join(tmpdir.name, "corners.vnl")
        with open(vnl, "w") as f:
            f.write("# filename x y level\n")
            for c in order:
                for m in sorted(cams[c]):
                    at = {(int(round(b[0] / 0.04)), int(round(b[1] / 0.04))): q for b, q in cams[c][m]}
                    for iy in range(7):
                        for ix in range(10):
                            q = at.get((ix, iy))
                            f.write("%s-%s.png %s\n" % (c, m, "%.6f %.6f 0" % tuple(q) if q else "- - -"))
        out = os.path.join(tmpdir.name, "mrcal_out")
        os.makedirs(out, exist_ok=True)
        cmd = ["mrcal-calibrate-cameras", "--corners-cache", vnl, "--lensmodel", "LENSMODEL_OPENCV8",
               "--focal", "458", "--object-spacing", "0.04", "--object-width-n", "10",
               "--object-height-n", "7", "--imagersize", str(w), str(h), "--outdir", out,
               "%s-*.png" % order[0], "%s-*.png" % order[1]]
        t, r = fastest(a.repeats, lambda: subprocess.run(cmd, capture_output=True, text=True))
        if r.returncode == 0:
            import mrcal
            m1 = mrcal.cameramodel(os.path.join(out, "camera-1.cameramodel"))
            rt = m1.extrinsics_rt_fromref()
            rows.append(("mrcal-calibrate-cameras (its whole run)", t, float(np.linalg.norm(rt[3:])),
                         float(np.degrees(np.linalg.norm(rt[:3])))))
        else:
            print("mrcal-calibrate-cameras failed:", r.stderr.strip().splitlines()[-1:])
    base = rows[0][1]
    print("%-56s %8s %9s %10s %9s" % ("method", "seconds", "/orthocal", "baseline", "angle deg"))
    for name, t, b, ang in rows:
        if t is None:
            print("%-56s %8s  (python3-mrcal is not installed)" % (name, "-"))
        else:
            print("%-56s %8.3f %9.2f %10.6f %9.4f" % (name, t, t / base, b, ang))


if __name__ == "__main__":
    main()
