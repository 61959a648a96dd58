#!/usr/bin/python3
"""The whole camera calibration, side by side, from the same corners file (docs/performance.md).

    /usr/bin/python3 bench/calibration_speed.py CORNERS.csv WxH [--orthocal BIN] [--repeats N]

Times, each the fastest of N runs (3) on this machine, in one process run after another:
  * orthocal: `orthocal calibrate CORNERS.csv --image-size WxH -o calib.json`, the process from
    reading the corners to writing calib.json (its start, search, alternation, outliers, inverse,
    uncertainty and summary);
  * OpenCV (Debian's python3-opencv): cv2.calibrateCamera with the 5-coefficient model, then
    CALIB_RATIONAL_MODEL from it, with and without CALIB_USE_LU;
  * mrcal (Debian's python3-mrcal): LENSMODEL_OPENCV8 and then the splined stereographic model,
    as `orthocal compare` runs it (src/compare/mrcal_baseline.py's optimize), seeded from
    OpenCV's rational fit, whose time is not counted.
A baseline that is not installed is left out with a note. The corners file is orthocal's corner
CSV (docs/formats.md): one pose per value of `pose` (or of `image` without it), level 1 only.
"""

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "src", "compare"))


def read_views(path):
    views = {}
    order = []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            if float(row.get("level") or 1) != 1:
                continue
            key = row.get("pose") or row["image"]
            if key not in views:
                views[key] = ([], [])
                order.append(key)
            views[key][0].append([float(row["board_x"]), float(row["board_y"]), float(row["board_z"])])
            views[key][1].append([float(row["pixel_x"]), float(row["pixel_y"])])
    return [(np.array(views[k][0], np.float32), np.array(views[k][1], np.float32)) for k in order
            if len(views[k][0]) >= 6]


def fastest(repeats, run):
    best = float("inf")
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = run()
        best = min(best, time.perf_counter() - t0)
    return best, result


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("corners")
    p.add_argument("size", help="the images' size, WxH")
    p.add_argument("--orthocal", default=os.path.join(HERE, "..", "build", "orthocal"))
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    views = read_views(a.corners)
    print("%s: %d views, %d corners, %dx%d" % (a.corners, len(views), sum(len(v[1]) for v in views), w, h))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "calib.json")
        cmd = [a.orthocal, "calibrate", a.corners, "--image-size", a.size, "-o", out]
        t, _ = fastest(a.repeats, lambda: subprocess.run(cmd, check=True, capture_output=True))
        rows.append(("orthocal calibrate (corners to calib.json)", t, ""))
    try:
        import cv2
    except ImportError:
        cv2 = None
        rows.append(("OpenCV", None, "python3-opencv is not installed"))
    seed = None
    if cv2 is not None:
        obj = [v[0] for v in views]
        img = [v[1].reshape(-1, 1, 2) for v in views]
        def two_starts(lu):
            # The 5-coefficient model, then the rational one from it (cold, the rational model
            # often stalls in a poor minimum).
            extra = cv2.CALIB_USE_LU if lu else 0
            r5 = cv2.calibrateCamera(obj, img, (w, h), None, None, flags=extra)
            return cv2.calibrateCamera(obj, img, (w, h), r5[1], r5[2], flags=extra | cv2.CALIB_RATIONAL_MODEL | cv2.CALIB_USE_INTRINSIC_GUESS)

        for name, lu in (("OpenCV rational (from its 5-coefficient fit)", False),
                         ("the same, CALIB_USE_LU", True)):
            t, r = fastest(a.repeats, lambda: two_starts(lu))
            rows.append((name, t, "RMS %.4f px" % r[0]))
            seed = r
    try:
        import mrcal  # noqa: F401
        import mrcal_baseline as mb
    except ImportError:
        mb = None
        rows.append(("mrcal", None, "python3-mrcal is not installed"))
    if mb is not None and seed is not None:
        _, k, dist, rvecs, tvecs = seed
        train = [{"board": v[0].astype(float).tolist(), "pixel": v[1].astype(float).tolist()} for v in views]
        poses = [np.concatenate([r.ravel(), t.ravel()]) for r, t in zip(rvecs, tvecs)]
        d = (list(dist.ravel()) + [0.0] * 8)[:8]
        i8_seed = np.array([k[0, 0], k[1, 1], k[0, 2], k[1, 2]] + d, dtype=float)

        def opencv8():
            i8 = i8_seed.copy()
            p8, _ = mb.optimize("LENSMODEL_OPENCV8", i8, poses, train, (w, h))
            return i8, p8

        t8, (i8, p8) = fastest(a.repeats, opencv8)
        rows.append(("mrcal LENSMODEL_OPENCV8 (from OpenCV's seed)", t8,
                     "RMS %.4f px" % mb.rms_of("LENSMODEL_OPENCV8", i8, p8, train)))
        nx = 10
        ny = max(2, int(round(nx * h / w)))
        fov = 2 * np.degrees(np.arctan2(0.5 * w, i8[0])) * 1.05
        splined = "LENSMODEL_SPLINED_STEREOGRAPHIC_order=3_Nx=%d_Ny=%d_fov_x_deg=%d" % (nx, ny, int(np.ceil(fov)))

        def spline():
            isp = np.zeros(mrcal.lensmodel_num_params(splined))
            isp[:4] = i8[:4]
            observed = [mb.project(np.array(v["board"]), rt, "LENSMODEL_OPENCV8", i8) for v, rt in zip(train, p8)]
            ps, _ = mb.optimize(splined, isp, p8, train, (w, h), observed=observed, core=False)
            ps, _ = mb.optimize(splined, isp, ps, train, (w, h))
            return isp, ps

        ts, (isp, ps) = fastest(a.repeats, spline)
        rows.append(("mrcal splined (OPENCV8, then the spline)", t8 + ts,
                     "RMS %.4f px" % mb.rms_of(splined, isp, ps, train)))
    base = rows[0][1]
    print("%-48s %9s %9s  %s" % ("method", "seconds", "/orthocal", ""))
    for name, t, note in rows:
        if t is None:
            print("%-48s %9s %9s  %s" % (name, "-", "-", note))
        else:
            print("%-48s %9.3f %9.2f  %s" % (name, t, t / base, note))


if __name__ == "__main__":
    main()
