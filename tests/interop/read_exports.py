#!/usr/bin/python3
"""Reads orthocal's exports with their consumers' own readers (tests/cli/export_command_test.cc).

Usage: read_exports.py DIR. DIR holds rays.csv (ray_x,ray_y,ray_z), the exports and frame.png.
For each export it projects the rays as its consumer would and writes DIR/<export>.pixels.csv;
it remaps frame.png with each maps file into DIR/remapped_<ext>.png. Exit 3: a module is missing.
"""
import os
import sys

try:
    import cv2
    import numpy as np
    import yaml
except ImportError as e:
    print("missing:", e)
    sys.exit(3)

d = sys.argv[1]
rays = np.loadtxt(os.path.join(d, "rays.csv"), delimiter=",", skiprows=1).reshape(-1, 3)
rvec = tvec = np.zeros(3)


def save(name, pixels):
    np.savetxt(os.path.join(d, name + ".pixels.csv"), np.asarray(pixels).reshape(-1, 2), delimiter=",",
               header="pixel_x,pixel_y", comments="", fmt="%.10f")


def opencv_project(k, dist, fisheye):
    if fisheye:
        p, _ = cv2.fisheye.projectPoints(rays.reshape(-1, 1, 3), rvec, tvec, k, np.asarray(dist, float).reshape(4, 1))
    else:
        p, _ = cv2.projectPoints(rays, rvec, tvec, k, np.asarray(dist, float))
    return p.reshape(-1, 2)


# OpenCV FileStorage yml, with OpenCV's reader.
fs = cv2.FileStorage(os.path.join(d, "camera.yml"), cv2.FILE_STORAGE_READ)
k = fs.getNode("camera_matrix").mat()
dist = fs.getNode("distortion_coefficients").mat().ravel()
fisheye = fs.getNode("distortion_model").string() == "opencv-fisheye-4"
assert int(fs.getNode("image_width").real()) > 0
save("camera.yml", opencv_project(k, dist, fisheye))

# The Kalibr camchain: the yaml Kalibr reads, projected by its distortion model.
cam = yaml.safe_load(open(os.path.join(d, "camchain.yaml")))["cam0"]
fx, fy, cx, cy = cam["intrinsics"]
k = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
assert cam["camera_model"] == "pinhole"
coeffs = cam["distortion_coeffs"]
if cam["distortion_model"] == "radtan":
    save("camchain.yaml", opencv_project(k, list(coeffs) + [0.0], False))
else:
    assert cam["distortion_model"] == "equidistant"
    save("camchain.yaml", opencv_project(k, coeffs, True))

# ROS camera_info.
info = yaml.safe_load(open(os.path.join(d, "camera_info.yaml")))
k = np.array(info["camera_matrix"]["data"], float).reshape(3, 3)
dist = info["distortion_coefficients"]["data"]
save("camera_info.yaml", opencv_project(k, dist, info["distortion_model"] == "equidistant"))

# mrcal's .cameramodel, with mrcal's own reader and projection.
try:
    import mrcal
    model = mrcal.cameramodel(os.path.join(d, "camera.cameramodel"))
    lensmodel, intrinsics = model.intrinsics()
    save("camera.cameramodel", mrcal.project(rays, lensmodel, intrinsics))
except ImportError:
    print("python3-mrcal is not installed: the .cameramodel was not read")

# The maps: numpy's .npy and OpenCV's yml, each through cv2.remap.
frame = cv2.imread(os.path.join(d, "frame.png"), cv2.IMREAD_UNCHANGED)
m = np.load(os.path.join(d, "maps.npy"))
assert m.dtype == np.float32 and m.ndim == 3 and m.shape[2] == 2, (m.dtype, m.shape)
cv2.imwrite(os.path.join(d, "remapped_npy.png"), cv2.remap(frame, m, None, cv2.INTER_LINEAR))
fs = cv2.FileStorage(os.path.join(d, "maps.yml"), cv2.FILE_STORAGE_READ)
mx, my = fs.getNode("mapx").mat(), fs.getNode("mapy").mat()
cv2.imwrite(os.path.join(d, "remapped_yml.png"), cv2.remap(frame, mx, my, cv2.INTER_LINEAR))
print("read every export")
