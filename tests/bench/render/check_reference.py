#!/usr/bin/python3
"""@brief Closed-form checks of the numpy stand-in reference (bench_common.reference_render) before
its images are used to score anything: chord lengths, opacity accumulation, MIP of a ramp.

Run by hand (render_bench.py runs it first): /usr/bin/python3 tests/bench/render/check_reference.py
Exits non-zero with the failing check named.
"""
import math
import pathlib
import sys

import numpy as np

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402


def box_chords(vox2world, dims, camera, width, height):
    """Brute-force chord length of every pixel's ray through the box [-0.5, dims-0.5] (voxel
    space), by bisection on the inside/outside test along the ray: independent of the slab clip."""
    eye, dirs = bc.pinhole_rays(camera, width, height)
    inv = np.linalg.inv(vox2world)
    lo, hi = -0.5, np.array(dims) - 0.5
    ts = np.linspace(0.0, 3000.0, 30001)  # 0.1 mm along the ray
    out = np.zeros(len(dirs))
    for r, d in enumerate(dirs):
        p = eye[None, :] + ts[:, None] * d[None, :]
        v = p @ inv[:3, :3].T + inv[:3, 3]
        inside = np.all((v >= lo) & (v <= hi), axis=1)
        out[r] = inside.sum() * (ts[1] - ts[0])
    return out.reshape(height, width)


def main():
    dims = (20, 16, 12)  # nx, ny, nz
    spacing = (1.5, 1.0, 2.0)
    vox2lps = np.diag(list(spacing) + [1.0])
    vox2lps[:3, 3] = (-10.0, 5.0, 3.0)
    # A rotation about z so that rays cross the box obliquely in voxel space.
    a = math.radians(30)
    rot = np.eye(4)
    rot[:2, :2] = [[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]]
    vox2lps = rot @ vox2lps
    c = bc.volume_centre(np.zeros(dims[::-1]), vox2lps)
    cam = {"type": "pinhole", "eye": list(c + [7.0, -80.0, 9.0]), "look_at": list(c),
           "up": [0, 0, 1], "fov_y_deg": 30}
    w, h = 24, 18
    chords = box_chords(vox2lps, dims, cam, w, h)
    failures = []

    # X-ray of a constant volume: value times the chord length.
    value = 3.0
    vol = np.full(dims[::-1], value, dtype=np.float32)
    scene = bc.make_scene("xray", cam, step_voxels=0.5)
    xr = bc.reference_render(vol, vox2lps, scene, w, h)
    err = np.abs(xr - value * chords).max()
    if not err < value * 0.25:  # chords are brute-forced at 0.1 mm: both ends +-0.1 mm
        failures.append(f"xray of a constant volume: max error {err:.3f} (want < 0.75)")
    if not (chords > 0).sum() > 0.3 * w * h:
        failures.append("camera misses the test box")

    # DVR of a constant TF alpha a: A = 1 - (1 - a)^(L / voxel), colour = A * rgb.
    alpha = 0.05
    scene = bc.make_scene("dvr", cam, step_voxels=0.5, early_termination=1.0)
    scene["transfer_function"]["points"] = [{"value": -10, "rgba": [0.2, 0.4, 0.8, alpha]},
                                            {"value": 10, "rgba": [0.2, 0.4, 0.8, alpha]}]
    dvr = bc.reference_render(vol, vox2lps, scene, w, h)
    expect_a = 1.0 - (1.0 - alpha) ** (chords / bc.voxel_mm(vox2lps))
    err = np.abs(dvr[..., 2] - 0.8 * expect_a).max()
    if not err < 0.01:
        failures.append(f"dvr of constant alpha: max error {err:.4f} (want < 0.01)")

    # MIP of a ramp along i: the largest i the ray reaches (to within a step and clamping).
    ramp = np.broadcast_to(np.arange(dims[0], dtype=np.float32)[None, None, :],
                           dims[::-1]).copy()
    scene = bc.make_scene("mip", cam, step_voxels=0.25)
    mip = bc.reference_render(ramp, vox2lps, scene, w, h)
    hit = chords > 2.0
    if not (mip[hit].max() > dims[0] - 1.5 and mip[hit].min() >= 0):
        failures.append(f"mip of a ramp out of range: {mip[hit].min()}..{mip[hit].max()}")

    # PFM round trip (row order and channels).
    tmp = pathlib.Path("/tmp") / f"check_reference_{id(failures)}.pfm"
    bc.write_pfm(tmp, dvr)
    back = bc.read_pfm(tmp)
    tmp.unlink()
    if not np.array_equal(back, dvr):
        failures.append("PFM round trip changed the image")

    if failures:
        for f in failures:
            print(f"check_reference: FAIL {f}")
        sys.exit(1)
    print("check_reference: numpy reference matches the closed forms (xray chords, dvr "
          "opacity, mip ramp, PFM)")


if __name__ == "__main__":
    main()
