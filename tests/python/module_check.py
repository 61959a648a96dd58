#!/usr/bin/python3
"""Exercises the orthocal Python module (tests/cli/export_command_test.cc runs it).

Usage: module_check.py CAMERA_CALIB PLANE_CALIB DIR. Reads DIR/points.csv (x,y,z), DIR/pixels.csv
(pixel_x,pixel_y) and DIR/board.csv (board_x,board_y,level); writes what the module computes for
them into DIR/py_*.csv, for the test to compare with `orthocal map`. Checks the shapes, dtypes and
errors itself.
"""
import os
import sys

import numpy as np

import orthocal

camera = orthocal.load(sys.argv[1])
plane = orthocal.Calibration(sys.argv[2])
d = sys.argv[3]


def load(name):
    return np.loadtxt(os.path.join(d, name), delimiter=",", skiprows=1, ndmin=2)


def save(name, a):
    np.savetxt(os.path.join(d, name), a, delimiter=",", fmt="%.12f")


assert camera.kind == "camera" and plane.kind == "plane", (camera.kind, plane.kind)
assert (camera.width, camera.height) == (800, 600)
save("py_project.csv", camera.project(load("points.csv")))
save("py_unproject.csv", camera.unproject(load("pixels.csv")))
assert camera.covered(load("pixels.csv")).dtype == np.bool_
one = camera.project(np.array([0.1, -0.05, 0.3]))
assert one.shape == (1, 2)

mapx, mapy = camera.undistort_maps(alpha=0.0)
assert mapx.shape == (600, 800) and mapx.dtype == np.float32 and mapy.shape == mapx.shape
image = (np.arange(600 * 800) % 251).astype(np.uint8).reshape(600, 800)
out = camera.correct(image)
assert out.shape == (600, 800) and out.dtype == np.uint8
colour = camera.correct(np.dstack([image, image, image]))
assert colour.shape == (600, 800, 3)

# The export orthocal export would write, in the library's choice (the test compares the text).
exported = camera.export("opencv")
assert exported["model"] in exported["tried"] and exported["rms"] < 0.1, exported["tried"]
assert len(exported["dist"]) in (4, 5, 8), exported["dist"]
with open(os.path.join(d, "py_export.yml"), "w") as f:
    f.write(exported["text"])

board = load("board.csv")
forward = plane.forward(board)
save("py_forward.csv", forward)
save("py_inverse.csv", plane.inverse(forward))

for call, text in [(lambda: camera.forward(board), "camera model"),
                   (lambda: plane.project(load("points.csv")), "plane model"),
                   (lambda: camera.project(np.zeros((4, 2))), "N×3"),
                   (lambda: camera.project(load("points.csv"), level=7.0), "outside the calibrated levels"),
                   (lambda: camera.correct(np.zeros((10, 10), np.uint8)), "10x10"),
                   (lambda: camera.export("yaml"), "give opencv, kalibr, mrcal or ros"),
                   (lambda: plane.export("opencv"), "camera model"),
                   (lambda: orthocal.load(os.path.join(d, "absent.json")), "absent.json")]:
    try:
        call()
    except ValueError as e:
        assert text in str(e), (text, str(e))
    else:
        raise AssertionError("no error: " + text)
print("module ok")
