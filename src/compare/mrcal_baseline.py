# mrcal as a baseline of `orthocal compare` on multi-view sets (docs/comparison.md).
#
# Run by compare with Debian's python3 when it can import mrcal: python3 this.py IN.json OUT.json.
# IN: {"width", "height", "train": [{"board": [[x,y,z]...], "pixel": [[u,v]...], "pose": [6]}...],
#      "held": [{"board", "pixel", "half": [0|1...]}...], "seed": {"fx","fy","cx","cy","dist":[5, 8 or 12]},
#      "models": ["opencv8", "splined"]}
# OUT: {"opencv8": {"fit_rms", "params", "errors": [...], "ms"}, "splined": {...}} or {"error": "..."}.
# A rig ("rig": true; rig_main below): {"width", "height", "step", "nx", "ny", "seeds": [per
# camera], "extrinsics": [[6] per camera but the first], "frames": [[6] per training moment],
# "train": [{"frame", "camera", "board", "pixel"}...], "held": [{"a", "b", "board_a", "pixel_a",
# "board_b", "pixel_b"}...]} gives {"opencv8": {"errors", "ms", "params"}}.
#
# The board is the reference frame and every view a camera pose sharing one intrinsics (a moving
# camera before a fixed board is the same geometry as a fixed camera before a moving board), so
# that any target, not only a uniform chessboard, is mrcal's: the board's points are mrcal's
# fixed points. mrcal runs with its regularisation and without outlier rejection. The splined
# stereographic model (order 3, Nx = 10, Ny from the aspect ratio) starts from the OPENCV8 fit:
# its spline is first fitted to OPENCV8's projections at the training points, its core fixed.
# A held-out view's pose: from half of its corners, the intrinsics fixed (Levenberg-Marquardt on
# the pixels through mrcal.project), scored on the other half, and the other way round.

import json
import sys
import time

import numpy as np
import mrcal


def rt_of(pose):
    return np.array(pose, dtype=float)


def project(points_board, rt, lensmodel, intrinsics):
    return mrcal.project(mrcal.transform_point_rt(rt, points_board), lensmodel, intrinsics)


def optimize(lensmodel, intrinsics, poses, train, imagersize, fix_intrinsics=False, observed=None,
             core=True):
    """Every training view's pose and (unless fixed) the intrinsics; returns the RMS per point."""
    points = []
    index_of = {}
    obs = []
    idx = []
    for v, view in enumerate(train):
        pixels = view["pixel"] if observed is None else observed[v]
        for b, p in zip(view["board"], pixels):
            key = tuple(b)
            if key not in index_of:
                index_of[key] = len(points)
                points.append(b)
            obs.append([p[0], p[1], 1.0])
            idx.append([index_of[key], 0, v])
    points = np.array(points, dtype=float)
    extrinsics = np.array(poses, dtype=float)
    cameras = intrinsics[None, :].copy()  # one physical camera
    stats = mrcal.optimize(cameras, extrinsics, None, points,
                           None, None,
                           np.array(obs, dtype=float), np.array(idx, dtype=np.int32),
                           lensmodel=lensmodel,
                           imagersizes=np.array([imagersize], dtype=np.int32),
                           Npoints_fixed=len(points),
                           do_optimize_intrinsics_core=not fix_intrinsics and core,
                           do_optimize_intrinsics_distortions=not fix_intrinsics,
                           do_optimize_extrinsics=True,
                           do_optimize_frames=False,
                           do_apply_outlier_rejection=False,
                           do_apply_regularization=True,
                           point_min_range=1e-6,
                           point_max_range=1e6,
                           verbose=False)
    intrinsics[:] = cameras[0]
    return extrinsics, stats


def rms_of(lensmodel, intrinsics, poses, views):
    e = []
    for rt, view in zip(poses, views):
        q = project(np.array(view["board"], dtype=float), rt, lensmodel, intrinsics)
        e.append(np.linalg.norm(q - np.array(view["pixel"]), axis=1))
    e = np.concatenate(e)
    e = np.where(np.isfinite(e), e, 1e3)
    return float(np.sqrt(np.mean(e * e)))


def fit_pose(board, pixel, lensmodel, intrinsics, start):
    """Levenberg-Marquardt on the pixels, 6 parameters, forward differences."""
    rt = np.array(start, dtype=float)

    def residual(x):
        return (project(board, x, lensmodel, intrinsics) - pixel).ravel()

    r = residual(rt)
    cost = r @ r
    lam = 1e-4
    for _ in range(50):
        j = np.empty((r.size, 6))
        for k in range(6):
            h = 1e-7 * max(1.0, abs(rt[k]))
            x = rt.copy()
            x[k] += h
            j[:, k] = (residual(x) - r) / h
        jtj = j.T @ j
        g = j.T @ r
        improved = False
        for _ in range(10):
            a = jtj + lam * np.diag(np.diag(jtj))
            step = -np.linalg.solve(a, g)
            x = rt + step
            rn = residual(x)
            if rn @ rn < cost:
                gain = cost - rn @ rn
                rt, r, cost = x, rn, rn @ rn
                lam = max(1e-10, lam / 10)
                improved = True
                if gain < 1e-14 * max(cost, 1e-30) or np.linalg.norm(step) < 1e-12:
                    return rt
                break
            lam *= 10
        if not improved:
            break
    return rt


def pnp_start(board, pixel, lensmodel, intrinsics):
    """A start from OpenCV's PnP on mrcal's unprojected rays."""
    import cv2
    rays = mrcal.unproject(np.ascontiguousarray(pixel, dtype=float), lensmodel, intrinsics)
    rays /= np.linalg.norm(rays, axis=1)[:, None]
    keep = np.isfinite(rays).all(axis=1) & (rays[:, 2] > 0.2)
    if keep.sum() < 4:
        raise RuntimeError("fewer than 4 corners unproject in front of the camera")
    normalised = rays[keep, :2] / rays[keep, 2:3]
    ok, rvec, tvec = cv2.solvePnP(np.ascontiguousarray(board[keep]), np.ascontiguousarray(normalised),
                                  np.eye(3), None, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise RuntimeError("solvePnP failed")
    return np.concatenate([rvec.ravel(), tvec.ravel()])


def held_out_errors(lensmodel, intrinsics, held):
    errors = []
    for view in held:
        board = np.array(view["board"], dtype=float)
        pixel = np.array(view["pixel"], dtype=float)
        half = np.array(view["half"])
        for fit_half in (0, 1):
            f = half == fit_half
            s = ~f
            if f.sum() < 4 or s.sum() == 0:
                continue
            rt = fit_pose(board[f], pixel[f], lensmodel, intrinsics, pnp_start(board[f], pixel[f], lensmodel, intrinsics))
            q = project(board[s], rt, lensmodel, intrinsics)
            e = np.linalg.norm(q - pixel[s], axis=1)
            # A corner the model cannot project counts 1000 px, as in orthocal's own protocol.
            errors.extend(np.where(np.isfinite(e), e, 1e3).tolist())
    return errors


def rig_main(spec):
    """A rig: every camera's OPENCV8 intrinsics, the extrinsics and a board pose per training
    moment in one solve (mrcal's board mode: the board's corners on a regular grid of `step`, the
    nodes no corner occupies missing). A held-out moment: the board's pose in camera a from a's
    corners, carried by the extrinsics into camera b, scored on b's corners."""
    w, h = spec["width"], spec["height"]
    step, nx, ny = spec["step"], spec["nx"], spec["ny"]
    lensmodel = "LENSMODEL_OPENCV8"
    intr = np.array([[s["fx"], s["fy"], s["cx"], s["cy"]] + (list(s["dist"]) + [0.0] * 8)[:8]
                     for s in spec["seeds"]], dtype=float)
    ext = np.array(spec["extrinsics"], dtype=float).reshape(-1, 6)
    frames = np.array(spec["frames"], dtype=float).reshape(-1, 6)
    train = sorted(spec["train"], key=lambda v: (v["frame"], v["camera"]))
    obs, idx = [], []
    for v in train:
        grid = np.zeros((ny, nx, 3))
        grid[:, :, 2] = -1.0
        for b, q in zip(v["board"], v["pixel"]):
            grid[int(round(b[1] / step)), int(round(b[0] / step))] = [q[0], q[1], 1.0]
        obs.append(grid)
        idx.append([v["frame"], v["camera"], v["camera"] - 1])
    obs = np.array(obs)
    t0 = time.time()
    mrcal.optimize(intr, ext, frames, None, obs, np.array(idx, dtype=np.int32), None, None,
                   lensmodel=lensmodel, imagersizes=np.array([[w, h]] * len(intr), dtype=np.int32),
                   calibration_object_spacing=step, do_optimize_intrinsics_core=True,
                   do_optimize_intrinsics_distortions=True, do_optimize_extrinsics=True,
                   do_optimize_frames=True, do_optimize_calobject_warp=False,
                   do_apply_outlier_rejection=False, do_apply_regularization=True, verbose=False)
    ms = (time.time() - t0) * 1000
    ref = np.zeros(6)

    def cam_from_ref(c):
        return ref if c == 0 else ext[c - 1]

    errors = []
    for m in spec["held"]:
        a, b = m["a"], m["b"]
        board_a, pixel_a = np.array(m["board_a"], float), np.array(m["pixel_a"], float)
        board_b, pixel_b = np.array(m["board_b"], float), np.array(m["pixel_b"], float)
        try:
            rt_a = fit_pose(board_a, pixel_a, lensmodel, intr[a], pnp_start(board_a, pixel_a, lensmodel, intr[a]))
        except RuntimeError:
            continue
        rt_ba = mrcal.compose_rt(cam_from_ref(b), mrcal.invert_rt(cam_from_ref(a)))
        q = mrcal.project(mrcal.transform_point_rt(mrcal.compose_rt(rt_ba, rt_a), board_b), lensmodel, intr[b])
        e = np.linalg.norm(q - pixel_b, axis=1)
        errors.extend(np.where(np.isfinite(e), e, 1e3).tolist())
    return {"opencv8": {"errors": errors, "ms": ms,
                        "params": int(intr.size + ext.size + frames.size)}}


def main():
    spec = json.load(open(sys.argv[1]))
    if spec.get("rig"):
        json.dump(rig_main(spec), open(sys.argv[2], "w"), allow_nan=False)
        return
    w, h = spec["width"], spec["height"]
    train = spec["train"]
    seed = spec["seed"]
    poses0 = [rt_of(v["pose"]) for v in train]
    out = {}
    t0 = time.time()
    # OPENCV8, from OpenCV's rational fit: fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6.
    opencv8 = "LENSMODEL_OPENCV8"
    dist = (list(seed["dist"]) + [0.0] * 8)[:8]
    i8 = np.array([seed["fx"], seed["fy"], seed["cx"], seed["cy"]] + dist, dtype=float)
    poses8, _ = optimize(opencv8, i8, poses0, train, (w, h))
    ms8 = (time.time() - t0) * 1000
    if "opencv8" in spec["models"]:
        out["opencv8"] = {"fit_rms": rms_of(opencv8, i8, poses8, train),
                          "params": int(i8.size + 6 * len(train)),
                          "errors": held_out_errors(opencv8, i8, spec["held"]),
                          "ms": ms8}
    if "splined" in spec["models"]:
        t1 = time.time()
        # The field of view across the width under OPENCV8, with a margin.
        rays = mrcal.unproject(np.array([[0.0, seed["cy"]], [w - 1.0, seed["cy"]]]), opencv8, i8)
        rays /= np.linalg.norm(rays, axis=1)[:, None]
        fov = np.degrees(np.arccos(np.clip(rays[0] @ rays[1], -1, 1))) * 1.05
        if not np.isfinite(fov):
            fov = 2 * np.degrees(np.arctan2(0.5 * w, seed["fx"])) * 1.05
        nx = 10
        ny = max(2, int(round(nx * h / w)))
        splined = "LENSMODEL_SPLINED_STEREOGRAPHIC_order=3_Nx=%d_Ny=%d_fov_x_deg=%d" % (nx, ny, int(np.ceil(fov)))
        nparams = mrcal.lensmodel_num_params(splined)
        isp = np.zeros(nparams)
        isp[:4] = i8[:4]
        # The spline fitted to OPENCV8's projections at the training points, core fixed.
        observed = [project(np.array(v["board"], dtype=float), rt, opencv8, i8) for v, rt in zip(train, poses8)]
        poses_sp, _ = optimize(splined, isp, poses8, train, (w, h), observed=observed, core=False)
        poses_sp, _ = optimize(splined, isp, poses_sp, train, (w, h))
        out["splined"] = {"fit_rms": rms_of(splined, isp, poses_sp, train),
                          "params": int(nparams + 6 * len(train)),
                          "errors": held_out_errors(splined, isp, spec["held"]),
                          "ms": (time.time() - t1) * 1000,
                          "lensmodel": splined}
    json.dump(out, open(sys.argv[2], "w"), allow_nan=False)


if __name__ == "__main__":
    try:
        main()
    except Exception as e:  # every failure is reported, in the output file
        json.dump({"error": "%s: %s" % (type(e).__name__, e)}, open(sys.argv[2], "w"))
