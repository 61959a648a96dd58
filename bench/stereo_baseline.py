#!/usr/bin/python3
"""OpenCV's stereoCalibrate on a pair's corners: the classical peer of orthocal's rig extrinsics
(docs/calibration.md, "Rigs of several cameras").

    /usr/bin/python3 bench/stereo_baseline.py CAM0 CAM1 WxH [--fx F]

CAM0 and CAM1 are each an orthocal corners CSV (docs/formats.md: image, board_x, board_y,
board_z, pixel_x, pixel_y, tag_id, corner; a view per value of `pose`, or of `image` without it)
or a folder of yac's per-image corner files (../shared/realdata/yac/cam_april/cam0). Views are
matched by name, corners by (tag_id, corner). Each camera is calibrated alone with
cv2.calibrateCamera (5-coefficient and rational models) from a pinhole guess of focal length F
(default: the image width × 0.6; without a guess OpenCV's planar start fails on EuRoC's views:
fx 2030 for 458) and the principal point at the centre, then cv2.stereoCalibrate with the
intrinsics fixed and refined. Prints the baseline (board units) and the rotation angle (degrees)
of camera 1 from camera 0.
"""

import argparse
import csv
import glob
import os

import cv2
import numpy as np


def read_views(path):
    """{view name: {(tag, corner): (board xyz, pixel uv)}}"""
    views = {}
    if os.path.isdir(path):
        for f in sorted(glob.glob(os.path.join(path, "*.csv"))):
            corners = {}
            with open(f) as lines:
                for line in lines:
                    if line.startswith("#") or not line.strip():
                        continue
                    v = line.strip().split(",")
                    corners[(int(v[10]), int(v[11]))] = (
                        [float(v[7]), float(v[8]), float(v[9])], [float(v[5]), float(v[6])])
            views[os.path.basename(f)] = corners
        return views
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            name = row.get("pose") or row["image"]
            key = (int(float(row["tag_id"])), int(float(row["corner"])))
            views.setdefault(name, {})[key] = (
                [float(row["board_x"]), float(row["board_y"]), float(row["board_z"])],
                [float(row["pixel_x"]), float(row["pixel_y"])])
    return views


def arrays(corners, keys):
    return (np.array([corners[k][0] for k in keys], np.float32),
            np.array([corners[k][1] for k in keys], np.float32))


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("cam0")
    p.add_argument("cam1")
    p.add_argument("size", help="WxH")
    p.add_argument("--fx", type=float, default=0.0)
    a = p.parse_args()
    w, h = (int(x) for x in a.size.lower().split("x"))
    fx = a.fx or 0.6 * w
    v0, v1 = read_views(a.cam0), read_views(a.cam1)
    shared = [k for k in v0 if k in v1]
    guess = np.array([[fx, 0, (w - 1) / 2], [0, fx, (h - 1) / 2], [0, 0, 1]])
    for name, flags in (("5-coefficient", 0), ("rational-8", cv2.CALIB_RATIONAL_MODEL)):
        intrinsics = []
        for views in (v0, v1):
            obj, img = zip(*(arrays(c, sorted(c)) for c in views.values() if len(c) >= 8))
            rms, k, d, _, _ = cv2.calibrateCamera(list(obj), list(img), (w, h), guess.copy(), None,
                                                  flags=flags | cv2.CALIB_USE_INTRINSIC_GUESS)
            intrinsics.append((k, d))
            print(f"{name}: calibrateCamera rms {rms:.4f} px, fx {k[0, 0]:.2f}")
        obj, img0, img1 = [], [], []
        for view in shared:
            keys = sorted(set(v0[view]) & set(v1[view]))
            if len(keys) < 8:
                continue
            o, i0 = arrays(v0[view], keys)
            obj.append(o)
            img0.append(i0)
            img1.append(arrays(v1[view], keys)[1])
        (k0, d0), (k1, d1) = intrinsics
        for what, extra in (("intrinsics fixed", cv2.CALIB_FIX_INTRINSIC),
                            ("intrinsics refined", cv2.CALIB_USE_INTRINSIC_GUESS)):
            out = cv2.stereoCalibrate(obj, img0, img1, k0.copy(), d0.copy(), k1.copy(), d1.copy(),
                                      (w, h), flags=flags | extra)
            rms, r, t = out[0], out[5], out[6]
            angle = np.degrees(np.linalg.norm(cv2.Rodrigues(r)[0]))
            print(f"{name}, {what}: {len(obj)} shared views, rms {rms:.4f} px, "
                  f"baseline {np.linalg.norm(t):.6f}, rotation {angle:.4f} deg")


if __name__ == "__main__":
    main()
