#!/usr/bin/python3
"""The Python module against docs/formats.md's numpy recipe: project and unproject of N points.

Usage: PYTHONPATH=build/python bench/python_project.py CALIB.json [N]
CALIB.json is a camera model (e.g. from the wide_brown_30 commands in docs/calibration.md). Both
run in this process on the same points; the ratio is what docs/performance.md reports. The recipe
is taken from docs/formats.md itself, so the figure is for the code the docs show.
"""
import os
import sys
import time

import numpy as np

import orthocal

root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
calib = os.path.abspath(sys.argv[1])
n = int(sys.argv[2]) if len(sys.argv) > 2 else 1_000_000

doc = open(os.path.join(root, "docs", "formats.md")).read()
at = doc.index("Projecting camera-frame points by hand")
begin = doc.index("```python\n", at) + 10
recipe = doc[begin:doc.index("```", begin)]
recipe = recipe[:recipe.index("\nprint(")]  # the functions, not the example prints
namespace = {}
os.chdir(os.path.dirname(calib))
exec(compile(recipe.replace('open("calib.json")', "open(%r)" % calib), "recipe", "exec"), namespace)

cal = orthocal.load(calib)
rng = np.random.default_rng(1)
# Rays inside the calibrated frame: unproject random covered pixels, then scale to points.
pixels = np.column_stack([rng.uniform(0, cal.width - 1, n), rng.uniform(0, cal.height - 1, n)])
rays = cal.unproject(pixels)
ok = np.isfinite(rays).all(axis=1)
points = rays[ok] * rng.uniform(0.2, 2.0, ok.sum())[:, None]
pixels = pixels[ok]


def best(f, repeats=3):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t)
    return min(times), out


for name, mod, rec, repeats in [
    ("project", lambda: cal.project(points), lambda: namespace["project"](points), 3),
    ("unproject", lambda: cal.unproject(pixels[:100_000]), lambda: namespace["unproject"](pixels[:100_000]), 1),
]:
    tm, a = best(mod, repeats)
    tr, b = best(rec, repeats)
    d = np.nanmax(np.abs(a - b))
    count = len(a)
    print("%-9s %8d points: module %.3f s, numpy recipe %.3f s: %.1fx (largest difference %.2g)"
          % (name, count, tm, tr, tr / tm, d))
