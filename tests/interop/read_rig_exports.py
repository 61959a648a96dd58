#!/usr/bin/python3
"""Reads a rig's exports with their consumers' own readers (tests/cli/rig_command_test.cc):
OpenCV's FileStorage and stereoRectify (python3-opencv), PyYAML for Kalibr's camchain, mrcal's
cameramodel (python3-mrcal) and ROS's camera_calibration_parsers where installed.

Usage: read_rig_exports.py DIR. DIR holds points.csv (x, y, z: points in the reference camera's
orthocal frame), stereo.yml, camchain.yaml, mrcal/<id>.cameramodel, ros/<id>.yaml, and
pixels.csv (orthocal's pixels of the points in both cameras: x0, y0, x1, y1). For each export it
writes DIR/<export>.right.csv: the consumer's pixel of each point in the second camera, through
its own extrinsics and intrinsics; and for the rectified pair (stereo.yml, ros) DIR/<export>.rect.csv:
the rectified pixels of orthocal's pixels in both cameras (xl, yl, xr, yr). It checks that
cv2.stereoRectify on stereo.yml's K, D, R, T reproduces its R1, R2, P1, P2, Q. Exit 3: a module is
missing.
"""
import os
import re
import sys

try:
    import cv2
    import numpy as np
    import yaml
except ImportError as e:
    print("missing:", e)
    sys.exit(3)

d = sys.argv[1]
points = np.loadtxt(os.path.join(d, "points.csv"), delimiter=",", skiprows=1).reshape(-1, 3)
pixels = np.loadtxt(os.path.join(d, "pixels.csv"), delimiter=",", skiprows=1).reshape(-1, 4)
zero = np.zeros(3)


def rodrigues_lines(path):
    """The rotations from orthocal's frames that an export states in its header, in order."""
    out = []
    for line in open(path):
        m = re.search(r"Rodrigues ([^)]*)\)", line)
        if m:
            out.append(np.array([float(v) for v in m.group(1).split()]))
    return out


def rotate(rvec, p):
    return (cv2.Rodrigues(np.asarray(rvec, float))[0] @ p.T).T


def project(p, k, dist, fisheye):
    if fisheye:
        q, _ = cv2.fisheye.projectPoints(p.reshape(-1, 1, 3), zero, zero, k, np.asarray(dist, float).reshape(4, 1))
    else:
        q, _ = cv2.projectPoints(p, zero, zero, k, np.asarray(dist, float))
    return q.reshape(-1, 2)


def rectify(px, k, dist, r, p, fisheye):
    px = np.ascontiguousarray(px.reshape(-1, 1, 2))
    if fisheye:
        q = cv2.fisheye.undistortPoints(px, k, np.asarray(dist, float).reshape(4, 1), R=r, P=p)
    else:
        q = cv2.undistortPoints(px, k, np.asarray(dist, float), R=r, P=p)
    return q.reshape(-1, 2)


def save(name, values, header):
    np.savetxt(os.path.join(d, name), np.asarray(values), delimiter=",", header=header, comments="", fmt="%.10f")


# OpenCV's stereo yml: the second camera's pixels through R, T, K2, D2; the rectification again by
# OpenCV from the file's own K, D, R, T.
fs = cv2.FileStorage(os.path.join(d, "stereo.yml"), cv2.FILE_STORAGE_READ)
node = lambda n: fs.getNode(n).mat()
k1, d1, k2, d2, r, t = node("K1"), node("D1").ravel(), node("K2"), node("D2").ravel(), node("R"), node("T")
fisheye = fs.getNode("distortion_model").string() == "opencv-fisheye-4"
size = (int(fs.getNode("image_width").real()), int(fs.getNode("image_height").real()))
alpha = fs.getNode("rectify_alpha").real()
c1 = node("rotation_from_orthocal_1").ravel()
p_left = rotate(c1, points)
p_right = (r @ p_left.T).T + t.ravel()
save("stereo.yml.right.csv", project(p_right, k2, d2, fisheye), "x,y")
if fisheye:
    R1, R2, P1, P2, Q = cv2.fisheye.stereoRectify(k1, d1.reshape(4, 1), k2, d2.reshape(4, 1), size, r, t,
                                                  flags=cv2.CALIB_ZERO_DISPARITY, newImageSize=size,
                                                  balance=alpha, fov_scale=1.0)
else:
    R1, R2, P1, P2, Q, _, _ = cv2.stereoRectify(k1, d1, k2, d2, size, r, t, flags=cv2.CALIB_ZERO_DISPARITY,
                                                alpha=alpha, newImageSize=size)
for name, mine in (("R1", R1), ("R2", R2), ("P1", P1), ("P2", P2), ("Q", Q)):
    assert np.allclose(mine, node(name), rtol=1e-9, atol=1e-9), (name, mine, node(name))
print("stereoRectify on stereo.yml's K, D, R, T reproduces its R1, R2, P1, P2, Q")
tx = np.array([[0, -t[2, 0], t[1, 0]], [t[2, 0], 0, -t[0, 0]], [-t[1, 0], t[0, 0], 0]])
assert np.allclose(node("E"), tx @ r, atol=1e-12)
assert np.allclose(node("F"), np.linalg.inv(k2).T @ tx @ r @ np.linalg.inv(k1), atol=1e-12)
left = rectify(pixels[:, 0:2], k1, d1, R1, P1, fisheye)
right = rectify(pixels[:, 2:4], k2, d2, R2, P2, fisheye)
save("stereo.yml.rect.csv", np.hstack([left, right]), "xl,yl,xr,yr")

# Kalibr's camchain: cam1 from cam0 by T_cn_cnm1.
chain = yaml.safe_load(open(os.path.join(d, "camchain.yaml")))
rotations = rodrigues_lines(os.path.join(d, "camchain.yaml"))
cam0, cam1 = chain["cam0"], chain["cam1"]
assert "T_cn_cnm1" not in cam0 and len(cam1["T_cn_cnm1"]) == 4
T = np.array(cam1["T_cn_cnm1"], float)
p = (T[:3, :3] @ rotate(rotations[0], points).T).T + T[:3, 3]
fx, fy, cx, cy = cam1["intrinsics"]
k = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
if cam1["distortion_model"] == "radtan":
    save("camchain.yaml.right.csv", project(p, k, list(cam1["distortion_coeffs"]) + [0.0], False), "x,y")
else:
    assert cam1["distortion_model"] == "equidistant"
    save("camchain.yaml.right.csv", project(p, k, cam1["distortion_coeffs"], True), "x,y")

# mrcal: both models, the reference frame the first camera's classical frame.
ids = [fs.getNode("camera_1").string(), fs.getNode("camera_2").string()]
try:
    import mrcal
    m0 = mrcal.cameramodel(os.path.join(d, "mrcal", ids[0] + ".cameramodel"))
    m1 = mrcal.cameramodel(os.path.join(d, "mrcal", ids[1] + ".cameramodel"))
    assert np.allclose(m0.extrinsics_rt_fromref(), np.zeros(6), atol=1e-12)
    c0 = rodrigues_lines(os.path.join(d, "mrcal", ids[0] + ".cameramodel"))[0]
    ref = rotate(c0, points)
    lensmodel, intrinsics = m1.intrinsics()
    save("mrcal.right.csv", mrcal.project(mrcal.transform_point_rt(m1.extrinsics_rt_fromref(), ref), lensmodel,
                                          intrinsics), "x,y")
    print("mrcal read both .cameramodel files")
except ImportError:
    print("python3-mrcal is not installed: the .cameramodel files were not read")

# ROS: each camera_info's K, D, R, P: the rectified pixels of orthocal's pixels.
infos = []
for cam in ids:
    path = os.path.join(d, "ros", cam + ".yaml")
    try:
        import camera_calibration_parsers
        name, info = camera_calibration_parsers.readCalibration(path)
        assert name == cam, (name, cam)
        infos.append((np.array(info.K, float).reshape(3, 3), list(info.D), np.array(info.R, float).reshape(3, 3),
                      np.array(info.P, float).reshape(3, 4), info.distortion_model))
        how = "ROS's camera_calibration_parsers"
    except ImportError:
        y = yaml.safe_load(open(path))
        assert y["camera_name"] == cam
        infos.append((np.array(y["camera_matrix"]["data"], float).reshape(3, 3), y["distortion_coefficients"]["data"],
                      np.array(y["rectification_matrix"]["data"], float).reshape(3, 3),
                      np.array(y["projection_matrix"]["data"], float).reshape(3, 4), y["distortion_model"]))
        how = "YAML (python3-camera-calibration-parsers is not installed)"
(ka, da, ra, pa, model), (kb, db, rb, pb, _) = infos
left = rectify(pixels[:, 0:2], ka, da, ra, pa[:, :3], model == "equidistant")
right = rectify(pixels[:, 2:4], kb, db, rb, pb[:, :3], model == "equidistant")
save("ros.rect.csv", np.hstack([left, right]), "xl,yl,xr,yr")
print("camera_info files read by", how)
print("read every export")
