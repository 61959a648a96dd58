#!/usr/bin/python3
"""Reads orthocal's exports with their consumers' own readers (tests/cli/export_command_test.cc):
OpenCV's FileStorage (python3-opencv), mrcal.cameramodel (python3-mrcal), ROS's
camera_calibration_parsers (python3-camera-calibration-parsers), and PyYAML for Kalibr's camchain
(Kalibr is not in Debian; its reader is a YAML load).

Usage: read_exports.py DIR. DIR holds rays.csv (ray_x,ray_y,ray_z), the exports and frame.png.
For each export it projects the rays as its consumer would and writes DIR/<export>.pixels.csv;
it remaps frame.png with each maps file into DIR/remapped_<ext>.png. Exit 3: a module is missing.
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
rays = np.loadtxt(os.path.join(d, "rays.csv"), delimiter=",", skiprows=1).reshape(-1, 3)
tvec = np.zeros(3)


def stated_rotation(path):
    """The rotation from orthocal's camera frame the export states in its header comment."""
    for line in open(path):
        if "Rodrigues" in line:
            return np.array([float(v) for v in re.search(r"Rodrigues ([^)]*)\)", line).group(1).split()])
    raise AssertionError(path + ": no rotation stated")


def save(name, pixels):
    np.savetxt(os.path.join(d, name + ".pixels.csv"), np.asarray(pixels).reshape(-1, 2), delimiter=",",
               header="pixel_x,pixel_y", comments="", fmt="%.10f")


def opencv_project(k, dist, fisheye, rvec):
    """orthocal's rays through the exported model, its frame rotated by rvec from orthocal's."""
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
rotation = fs.getNode("rotation_from_orthocal").mat().ravel()
assert np.allclose(rotation, stated_rotation(os.path.join(d, "camera.yml")), atol=1e-8)
save("camera.yml", opencv_project(k, dist, fisheye, rotation))

# The Kalibr camchain: the yaml Kalibr reads, projected by its distortion model.
cam = yaml.safe_load(open(os.path.join(d, "camchain.yaml")))["cam0"]
fx, fy, cx, cy = cam["intrinsics"]
k = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]])
assert cam["camera_model"] == "pinhole"
coeffs = cam["distortion_coeffs"]
rotation = stated_rotation(os.path.join(d, "camchain.yaml"))
if cam["distortion_model"] == "radtan":
    save("camchain.yaml", opencv_project(k, list(coeffs) + [0.0], False, rotation))
else:
    assert cam["distortion_model"] == "equidistant"
    save("camchain.yaml", opencv_project(k, coeffs, True, rotation))

# ROS camera_info: with ROS's own parser (camera_calibration_parsers, python3-camera-calibration-parsers)
# where it is installed, else as the YAML it is.
try:
    import camera_calibration_parsers
    name, info = camera_calibration_parsers.readCalibration(os.path.join(d, "camera_info.yaml"))
    assert name == "orthocal" and info.width > 0 and info.height > 0, (name, info.width)
    k = np.array(info.K, float).reshape(3, 3)
    dist, model = list(info.D), info.distortion_model
    print("camera_info.yaml read by ROS's camera_calibration_parsers")
except ImportError:
    info = yaml.safe_load(open(os.path.join(d, "camera_info.yaml")))
    k = np.array(info["camera_matrix"]["data"], float).reshape(3, 3)
    dist, model = info["distortion_coefficients"]["data"], info["distortion_model"]
    print("camera_info.yaml read as YAML (python3-camera-calibration-parsers is not installed)")
save("camera_info.yaml", opencv_project(k, dist, model == "equidistant", stated_rotation(os.path.join(d, "camera_info.yaml"))))

# mrcal's .cameramodel, with mrcal's own reader and projection.
try:
    import mrcal
    model = mrcal.cameramodel(os.path.join(d, "camera.cameramodel"))
    lensmodel, intrinsics = model.intrinsics()
    # The reference frame is orthocal's camera frame: into the camera's by its extrinsics.
    save("camera.cameramodel", mrcal.project(mrcal.transform_point_rt(model.extrinsics_rt_fromref(), rays),
                                             lensmodel, intrinsics))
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
