#!/usr/bin/python3
"""Exercises the orthocal Python module on a rig (tests/cli/rig_command_test.cc runs it).

Usage: rig_check.py RIG_CALIB DIR. Reads DIR/points.csv (x, y, z: points in the reference
camera's frame), carries them into the second camera by the rig's extrinsics and projects them
with its model, into DIR/py_right.csv, for the test to compare with orthocal's own; checks the
rig's ids, the extrinsics' shapes and the errors itself.
"""
import os
import sys

import numpy as np

import orthocal

rig = orthocal.Rig(sys.argv[1])
d = sys.argv[2]
assert rig.cameras == ["left", "right"] and rig.reference == "left", (rig.cameras, rig.reference)
e = rig.extrinsics("right")
assert e["rotation"].shape == (3, 3) and e["covariance"].shape == (6, 6)
assert np.allclose(e["rotation"] @ e["rotation"].T, np.eye(3), atol=1e-12)
back = rig.extrinsics("left", "right")  # the inverse
assert np.allclose(back["rotation"] @ e["rotation"], np.eye(3), atol=1e-12)
assert np.allclose(back["rotation"] @ e["translation"] + back["translation"], 0, atol=1e-12)
points = np.loadtxt(os.path.join(d, "points.csv"), delimiter=",", skiprows=1, ndmin=2)
right = rig.camera("right")
assert right.kind == "camera"
pixels = right.project((e["rotation"] @ points.T).T + e["translation"])
np.savetxt(os.path.join(d, "py_right.csv"), pixels, delimiter=",", fmt="%.12f", header="x,y",
           comments="")
for bad in (lambda: orthocal.load(sys.argv[1]), lambda: rig.camera("middle")):
    try:
        bad()
        raise AssertionError("no error")
    except ValueError as x:
        assert "left, right" in str(x), str(x)
assert orthocal.load(sys.argv[1], camera="left").width == 752
print("the rig read by the Python module")
