"""@brief Shared pieces of the render benchmark: NIfTI level 0, scenes, PFM, metrics, and a numpy
ray caster that follows protocol/display/SCENE.md and rendernode/raycast (the stand-in reference).

The numpy caster mirrors `lightbox::raycast::traceRay` for pinhole cameras: box [-0.5, dims-0.5]
in voxel space, steps of `step` from the entry (the last cut at the exit) sampled at their
midpoints, each weighted or opacity-corrected by its own width, trilinear samples
clamped to the outer voxel centres, TF alpha per level-0 voxel corrected by dt / voxelMm, front to
back until `early_termination`. It is an independent implementation of the same maths, written
from SCENE.md, used to check VTK's placement (MIP) and as the reference while `lightbox-node
render --reference` does not exist. Only the shading-free case is implemented (ambient 1,
diffuse 0, specular 0), which is what the benchmark renders.
"""
import json
import math
import pathlib
import struct
import sys

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent.parent

# Soft-tissue curve of config/presets/ct-soft-tissue.json, inline (real HU -> RGBA, alpha per
# level-0 voxel). Inline so that VTK gets exactly the same points; no equal values (VTK's
# piecewise functions replace a point of equal value instead of making a step).
SOFT_TISSUE_POINTS = [
    (-1000, [0.0, 0.0, 0.0, 0.0]),
    (-200, [0.0, 0.0, 0.0, 0.0]),
    (-50, [0.75, 0.55, 0.40, 0.01]),
    (40, [0.80, 0.30, 0.25, 0.04]),
    (120, [0.90, 0.50, 0.40, 0.08]),
    (300, [1.0, 0.95, 0.85, 0.5]),
    (2000, [1.0, 1.0, 1.0, 0.8]),
]
# Grey ramp used to turn MIP values into the same 8-bit image in VTK and Lightbox.
MIP_WINDOW = (0.0, 2000.0)
NO_SHADING = {"ambient": 1.0, "diffuse": 0.0, "specular": 0.0}


def fail(msg):
    sys.exit(f"render bench: {msg}")


# ---------------------------------------------------------------------------------------------
# Volume
def read_nifti(path):
    """Level 0 from `lightbox-ingest extract`: (volume [k][j][i] float32 real units, 4x4
    voxel -> patient LPS mm). The sform is RAS (NIfTI); LPS flips x and y."""
    path = pathlib.Path(path)
    with open(path, "rb") as f:
        hdr = f.read(348)
        if len(hdr) != 348 or struct.unpack_from("<i", hdr, 0)[0] != 348:
            fail(f"{path}: not a little-endian NIfTI-1 file")
        dim = struct.unpack_from("<8h", hdr, 40)
        datatype = struct.unpack_from("<h", hdr, 70)[0]
        vox_offset = int(struct.unpack_from("<f", hdr, 108)[0])
        slope, inter = struct.unpack_from("<2f", hdr, 112)
        sform_code = struct.unpack_from("<h", hdr, 254)[0]
        srow = np.array(struct.unpack_from("<12f", hdr, 280), dtype=np.float64).reshape(3, 4)
        dtypes = {2: np.uint8, 4: np.int16, 512: np.uint16, 8: np.int32, 16: np.float32}
        if datatype not in dtypes:
            fail(f"{path}: NIfTI datatype {datatype} is not supported here")
        if sform_code <= 0:
            fail(f"{path}: no sform (lightbox-ingest extract always writes one)")
        nx, ny, nz = dim[1:4]
        f.seek(vox_offset)
        raw = np.fromfile(f, dtype=dtypes[datatype], count=nx * ny * nz)
    if raw.size != nx * ny * nz:
        fail(f"{path}: truncated voxel data")
    if slope == 0 or not math.isfinite(slope):
        slope, inter = 1.0, 0.0
    vol = (raw.astype(np.float32) * np.float32(slope) + np.float32(inter)).reshape(nz, ny, nx)
    ras = np.eye(4)
    ras[:3, :] = srow
    vox2lps = np.diag([-1.0, -1.0, 1.0, 1.0]) @ ras
    return vol, vox2lps


def volume_centre(vol, vox2world):
    nz, ny, nx = vol.shape
    return (vox2world @ np.array([(nx - 1) / 2, (ny - 1) / 2, (nz - 1) / 2, 1.0]))[:3]


def voxel_mm(vox2world):
    return float(min(np.linalg.norm(vox2world[:3, c]) for c in range(3)))


# ---------------------------------------------------------------------------------------------
# Scenes
def bench_camera(vol, vox2lps, fov_y_deg=30.0, distance_mm=800.0):
    """Anterior view of the CT in patient LPS (identity model): the eye in front of the patient
    (-y), superior up, so the image shows the patient's left on the right."""
    c = volume_centre(vol, vox2lps)
    eye = c + np.array([0.0, -distance_mm, 0.0])
    return {"type": "pinhole", "eye": [round(float(v), 3) for v in eye],
            "look_at": [round(float(v), 3) for v in c], "up": [0, 0, 1], "fov_y_deg": fov_y_deg}


def make_scene(mode, camera, step_voxels=0.5, lod_bias=0.0, early_termination=0.99,
               model=None, window=None):
    scene = {
        "mode": mode,
        "camera": camera,
        "model": {"matrix": model or [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]},
        "transfer_function": {"points": [{"value": v, "rgba": c} for v, c in SOFT_TISSUE_POINTS]},
        "shading": dict(NO_SHADING),
        "quality": {"step_voxels": step_voxels, "lod_bias": lod_bias,
                    "early_termination": early_termination},
    }
    if window:
        scene["window"] = window
    if mode == "iso":
        scene["iso"] = {"value": 300, "color": [0.9, 0.85, 0.78]}
    return scene


def light_field_model(vol, vox2lps):
    """Model matrix for the light field: volume centre at the screen centre, patient anterior
    (-y) towards the viewer (+z), superior (+z) up (+y), patient left (+x) to the right."""
    r = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])
    c = volume_centre(vol, vox2lps)
    m = np.eye(4)
    m[:3, :3] = r
    m[:3, 3] = -r @ c
    return [round(float(v), 6) for v in m.reshape(-1)]


# ---------------------------------------------------------------------------------------------
# Images
def read_pfm(path):
    """Standard PFM -> float32 array, row 0 at the top ([H, W] for Pf, [H, W, 3] for PF)."""
    with open(path, "rb") as f:
        kind = f.readline().strip()
        if kind not in (b"PF", b"Pf"):
            fail(f"{path}: not a PFM file")
        w, h = (int(v) for v in f.readline().split())
        scale = float(f.readline())
        dtype = "<f4" if scale < 0 else ">f4"
        ch = 3 if kind == b"PF" else 1
        data = np.fromfile(f, dtype=dtype, count=w * h * ch)
    if data.size != w * h * ch:
        fail(f"{path}: truncated PFM")
    img = data.reshape(h, w, ch) if ch == 3 else data.reshape(h, w)
    return np.ascontiguousarray(img[::-1]).astype(np.float32)


def write_pfm(path, img):
    img = np.asarray(img, dtype="<f4")
    kind = b"PF" if img.ndim == 3 else b"Pf"
    h, w = img.shape[:2]
    with open(path, "wb") as f:
        f.write(kind + b"\n" + f"{w} {h}\n-1.0\n".encode())
        f.write(np.ascontiguousarray(img[::-1]).tobytes())


def to_8bit(img, mode, window=None):
    """Display image for the metrics: DVR premultiplied RGB clamped to [0, 1]; MIP / X-ray grey
    through the window (lo, hi)."""
    img = np.asarray(img, dtype=np.float64)
    if mode in ("mip", "xray"):
        if img.ndim == 3:
            img = img[..., 0]
        lo, hi = window
        img = (img - lo) / (hi - lo)
    return np.rint(np.clip(img, 0.0, 1.0) * 255.0).astype(np.uint8)


def psnr(ref8, img8):
    import cv2
    return float(cv2.PSNR(ref8, img8))


def ssim(ref8, img8):
    """Mean SSIM (Wang et al. 2004: 11x11 Gaussian, sigma 1.5, K1 0.01, K2 0.03, L 255), with
    cv2.GaussianBlur for the local moments; colour images average their channels."""
    import cv2
    a = ref8.astype(np.float64)
    b = img8.astype(np.float64)
    if a.ndim == 2:
        a, b = a[..., None], b[..., None]
    c1, c2 = (0.01 * 255) ** 2, (0.03 * 255) ** 2
    blur = lambda x: cv2.GaussianBlur(x, (11, 11), 1.5)  # noqa: E731
    vals = []
    for ch in range(a.shape[2]):
        x, y = a[..., ch], b[..., ch]
        mx, my = blur(x), blur(y)
        sxx = blur(x * x) - mx * mx
        syy = blur(y * y) - my * my
        sxy = blur(x * y) - mx * my
        m = ((2 * mx * my + c1) * (2 * sxy + c2)) / ((mx * mx + my * my + c1) * (sxx + syy + c2))
        vals.append(m.mean())
    return float(np.mean(vals))


def image_shift(ref, img):
    """Sub-pixel translation between two grey images (OpenCV phase correlation), in pixels."""
    import cv2
    a = np.asarray(ref, dtype=np.float64)
    b = np.asarray(img, dtype=np.float64)
    if a.ndim == 3:
        a, b = a.mean(axis=2), b.mean(axis=2)
    win = cv2.createHanningWindow(a.shape[::-1], cv2.CV_64F)
    (dx, dy), _ = cv2.phaseCorrelate(a, b, win)
    return float(dx), float(dy)


# ---------------------------------------------------------------------------------------------
# The numpy stand-in reference
def pinhole_rays(camera, width, height):
    eye = np.array(camera["eye"], dtype=np.float64)
    f = np.array(camera["look_at"], dtype=np.float64) - eye
    f /= np.linalg.norm(f)
    r = np.cross(f, np.array(camera["up"], dtype=np.float64))
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    th = math.tan(math.radians(camera.get("fov_y_deg", 30.0)) / 2)
    px = (np.arange(width) + 0.5) * 2.0 / width - 1.0
    py = 1.0 - (np.arange(height) + 0.5) * 2.0 / height
    x, y = np.meshgrid(px * th * width / height, py * th)
    d = f[None, :] + x.reshape(-1, 1) * r[None, :] + y.reshape(-1, 1) * u[None, :]
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return eye, d


def _trilinear(flat, dims, p):
    nx, ny, nz = dims
    x = np.clip(p[:, 0], 0.0, nx - 1.0)
    y = np.clip(p[:, 1], 0.0, ny - 1.0)
    z = np.clip(p[:, 2], 0.0, nz - 1.0)
    i = np.minimum(np.floor(x).astype(np.int64), nx - 2)
    j = np.minimum(np.floor(y).astype(np.int64), ny - 2)
    k = np.minimum(np.floor(z).astype(np.int64), nz - 2)
    fx, fy, fz = x - i, y - j, z - k
    base = (k * ny + j) * nx + i
    sx, sy, sz = 1, nx, nx * ny
    v = lambda o: flat[base + o].astype(np.float64)  # noqa: E731
    c00 = v(0) + fx * (v(sx) - v(0))
    c10 = v(sy) + fx * (v(sy + sx) - v(sy))
    c01 = v(sz) + fx * (v(sz + sx) - v(sz))
    c11 = v(sz + sy) + fx * (v(sz + sy + sx) - v(sz + sy))
    c0 = c00 + fy * (c10 - c00)
    c1 = c01 + fy * (c11 - c01)
    return c0 + fz * (c1 - c0)


def reference_render(vol, vox2lps, scene, width, height, progress=None):
    """Pinhole render of `scene` (dvr: [H, W, 3] premultiplied RGB; mip, xray: [H, W])."""
    mode = scene.get("mode", "dvr")
    if mode not in ("dvr", "mip", "xray"):
        fail(f"the numpy reference renders dvr, mip and xray, not {mode}")
    sh = scene.get("shading", {})
    if mode == "dvr" and (sh.get("diffuse", 0.65) != 0 or sh.get("specular", 0.3) != 0
                          or sh.get("ambient", 0.25) != 1):
        fail("the numpy reference renders unshaded DVR only (ambient 1, diffuse 0, specular 0)")
    model = np.array(scene.get("model", {}).get("matrix", np.eye(4).reshape(-1)),
                     dtype=np.float64).reshape(4, 4)
    vox2world = model @ vox2lps
    world2vox = np.linalg.inv(vox2world)
    q = scene.get("quality", {})
    vmm = voxel_mm(vox2world)
    step = q.get("step_voxels", 0.5) * vmm
    et = q.get("early_termination", 0.99)
    nz, ny, nx = vol.shape
    dims = (nx, ny, nz)
    flat = vol.reshape(-1)

    eye, dirs = pinhole_rays(scene["camera"], width, height)
    ov = world2vox[:3, :3] @ eye + world2vox[:3, 3]
    dv = dirs @ world2vox[:3, :3].T
    # Slab clip against [-0.5, dims - 0.5], t from 0 (the eye) as pinholeRay does.
    lo = np.full(3, -0.5)
    hi = np.array(dims, dtype=np.float64) - 0.5
    t0 = np.zeros(len(dv))
    t1 = np.full(len(dv), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        for a in range(3):
            d = dv[:, a]
            inside = (ov[a] >= lo[a]) & (ov[a] <= hi[a])
            ta = (lo[a] - ov[a]) / d
            tb = (hi[a] - ov[a]) / d
            tn = np.where(d == 0, np.where(inside, -np.inf, np.inf), np.minimum(ta, tb))
            tf = np.where(d == 0, np.where(inside, np.inf, -np.inf), np.maximum(ta, tb))
            t0 = np.maximum(t0, tn)
            t1 = np.minimum(t1, tf)
    hit = t0 <= t1
    length = np.where(hit, t1 - t0, 0.0)
    n = np.where(hit, np.maximum(1, np.ceil(length / step)), 0).astype(np.int64)
    dt = np.where(n > 0, step, 0.0)

    # Rays sorted by sample count, longest first: at step k the live rays are a prefix.
    order = np.argsort(-n, kind="stable")
    n_s, t0_s, dt_s, dv_s = n[order], t0[order], dt[order], dv[order]
    len_s = length[order]
    count = len(n_s)
    acc = np.zeros((count, 3)) if mode == "dvr" else None
    alpha = np.zeros(count)
    out = np.full(count, -np.inf) if mode == "mip" else np.zeros(count)
    pts = np.array([p for p, _ in SOFT_TISSUE_POINTS], dtype=np.float64)
    tfc = np.array([c for _, c in SOFT_TISSUE_POINTS], dtype=np.float64)
    if mode == "dvr":
        tf = scene["transfer_function"]["points"]
        pts = np.array([p["value"] for p in tf], dtype=np.float64)
        tfc = np.array([p["rgba"] for p in tf], dtype=np.float64)
    kmax = int(n_s[0]) if count else 0
    for k in range(kmax):
        live = int(np.searchsorted(-n_s, -k, side="left"))  # rays with n > k
        if live == 0:
            break
        sl = slice(0, live)
        wk = np.minimum(dt_s[sl], len_s[sl] - k * dt_s[sl])  # the last step is cut
        t = t0_s[sl] + k * dt_s[sl] + 0.5 * wk
        p = ov[None, :] + dv_s[sl] * t[:, None]
        f = _trilinear(flat, dims, p)
        if mode == "xray":
            out[sl] += f * wk
        elif mode == "mip":
            np.maximum(out[sl], f, out=out[sl])
        else:
            a0 = np.interp(f, pts, tfc[:, 3])
            go = (alpha[sl] < et) & (a0 > 0)
            a = 1.0 - np.power(1.0 - np.clip(a0, 0.0, 1.0), wk / vmm)
            w = np.where(go, (1.0 - alpha[sl]) * a, 0.0)
            for c in range(3):
                acc[sl, c] += w * np.interp(f, pts, tfc[:, c])
            alpha[sl] += w
        if progress and k % 200 == 0:
            progress(k, kmax)
    if mode == "mip":
        out[~np.isfinite(out)] = 0.0
    res = np.empty_like(acc) if mode == "dvr" else np.empty_like(out)
    if mode == "dvr":
        res[order] = acc
        return res.reshape(height, width, 3).astype(np.float32)
    res[order] = out
    return res.reshape(height, width).astype(np.float32)


def dump_json(path, obj):
    pathlib.Path(path).write_text(json.dumps(obj, indent=2) + "\n")
