#!/usr/bin/python3
"""@brief VTK's vtkGPUVolumeRayCastMapper and vtkFixedPointVolumeRayCastMapper on a Lightbox scene:
same volume placement (patient LPS mm), camera, transfer function and sample distance; median
frame time and the images.

Run it under Xvfb (llvmpipe), e.g.
  xvfb-run -a -s "-screen 0 1024x768x24" /usr/bin/python3 tests/bench/render/vtk_mappers.py \
      --nifti ct.nii --scene scene.json --width 320 --height 240 --out DIR
For each --scene S.json it writes DIR/S.vtk-<mapper>.npy (float32, row 0 at the top: DVR
premultiplied RGB over black in [0, 1], MIP the grey of bench_common.MIP_WINDOW; VTK's framebuffer
is 8 bits per channel, so these are multiples of 1/255) and DIR/S.vtk.json (times, settings, GL
renderer).

One process per scene is safer: in VTK 9.1 on llvmpipe, a fixed-point render in a new window
after a GPU-mapper DVR render in the same process came out zoomed (about 1.15x; seen here).

Mapping of the Lightbox scene (protocol/display/SCENE.md) onto VTK:
- volume: the NIfTI's voxel -> LPS affine, times the scene's model matrix: spacing on the
  vtkImageData, the rotation and origin on the vtkVolume's user matrix;
- camera: eye/look_at/up/fov_y_deg -> position/focal point/view up/view angle (vertical);
- TF: the scene's inline points, RGB to vtkColorTransferFunction and alpha to
  vtkPiecewiseFunction; Lightbox alpha is per level-0 voxel, so the scalar opacity unit
  distance is the smallest voxel edge in world mm;
- step: quality.step_voxels * that edge as the sample distance, auto-adjust off (fixed point:
  interactive and still sample distances equal, image sample distance 1);
- shading off, linear interpolation, black background. MIP: MAXIMUM_INTENSITY_BLEND with a grey
  ramp over MIP_WINDOW and opacity 1.
"""
import argparse
import json
import pathlib
import statistics
import sys
import time

import numpy as np

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import bench_common as bc  # noqa: E402

import vtk  # noqa: E402
from vtk.util import numpy_support  # noqa: E402

MAPPERS = {"gpu": "vtkGPUVolumeRayCastMapper", "fixed": "vtkFixedPointVolumeRayCastMapper"}


def make_image(vol, vox2world):
    """vtkImageData holding the volume as int16 real values (the CT's HU fit), spacing from the
    affine, plus the 4x4 that places index*spacing in world mm."""
    nz, ny, nx = vol.shape
    spacing = [float(np.linalg.norm(vox2world[:3, c])) for c in range(3)]
    if vol.min() >= -32768 and vol.max() <= 32767 and np.all(vol == np.rint(vol)):
        data = np.ascontiguousarray(vol.astype(np.int16))
    else:
        data = np.ascontiguousarray(vol.astype(np.float32))
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetSpacing(*spacing)
    img.SetOrigin(0.0, 0.0, 0.0)
    arr = numpy_support.numpy_to_vtk(data.reshape(-1), deep=True)
    arr.SetName("scalars")
    img.GetPointData().SetScalars(arr)
    place = np.eye(4)
    place[:3, :3] = vox2world[:3, :3] / np.array(spacing)[None, :]
    place[:3, 3] = vox2world[:3, 3]
    m = vtk.vtkMatrix4x4()
    for r in range(4):
        for c in range(4):
            m.SetElement(r, c, float(place[r, c]))
    return img, m, spacing


def volume_property(scene, mode, unit_mm):
    prop = vtk.vtkVolumeProperty()
    prop.ShadeOff()
    prop.SetInterpolationTypeToLinear()
    color = vtk.vtkColorTransferFunction()
    opacity = vtk.vtkPiecewiseFunction()
    if mode == "mip":
        lo, hi = bc.MIP_WINDOW
        color.AddRGBPoint(lo, 0.0, 0.0, 0.0)
        color.AddRGBPoint(hi, 1.0, 1.0, 1.0)
        opacity.AddPoint(-1e6, 1.0)
        opacity.AddPoint(1e6, 1.0)
    else:
        for p in scene["transfer_function"]["points"]:
            r, g, b, a = p["rgba"]
            color.AddRGBPoint(p["value"], r, g, b)
            opacity.AddPoint(p["value"], a)
    color.ClampingOn()
    opacity.ClampingOn()
    prop.SetColor(color)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(unit_mm)
    return prop


def make_mapper(kind, mode, step_mm):
    m = getattr(vtk, MAPPERS[kind])()
    m.SetAutoAdjustSampleDistances(0)
    m.SetLockSampleDistanceToInputSpacing(0)
    m.SetSampleDistance(step_mm)
    if kind == "fixed":
        m.SetInteractiveSampleDistance(step_mm)
        m.SetImageSampleDistance(1.0)
        m.SetMinimumImageSampleDistance(1.0)
        m.SetMaximumImageSampleDistance(1.0)
    else:
        m.SetUseJittering(0)
    if mode == "mip":
        m.SetBlendModeToMaximumIntensity()
    else:
        m.SetBlendModeToComposite()
    return m


def gl_renderer(win):
    caps = win.ReportCapabilities() or ""
    for line in caps.splitlines():
        if line.startswith("OpenGL renderer string:"):
            return line.split(":", 1)[-1].strip()
    return "unknown"


def render_mapper(kind, img, place, scene, mode, width, height, frames, unit_mm, step_mm):
    cam = scene["camera"]
    mapper = make_mapper(kind, mode, step_mm)
    mapper.SetInputData(img)
    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(volume_property(scene, mode, unit_mm))
    volume.SetUserMatrix(place)
    ren = vtk.vtkRenderer()
    ren.SetBackground(0.0, 0.0, 0.0)
    ren.AddVolume(volume)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetMultiSamples(0)
    win.SetSize(width, height)
    win.AddRenderer(ren)
    c = ren.GetActiveCamera()
    c.SetPosition(*cam["eye"])
    c.SetFocalPoint(*cam["look_at"])
    c.SetViewUp(*cam["up"])
    c.OrthogonalizeViewUp()
    if cam.get("type", "pinhole") != "pinhole":
        bc.fail("vtk_mappers: only pinhole cameras are mapped")
    c.SetViewAngle(cam.get("fov_y_deg", 30.0))
    ren.ResetCameraClippingRange()

    pixels = vtk.vtkUnsignedCharArray()

    cpu = []

    def frame():
        c.Modified()  # make sure nothing is reused from the previous frame
        t, p = time.perf_counter(), time.process_time()
        win.Render()
        win.GetPixelData(0, 0, width - 1, height - 1, 1, pixels, 0)  # waits for the GPU (glFinish)
        # Process CPU time counts llvmpipe's and the fixed-point mapper's worker threads too.
        cpu.append((time.process_time() - p) * 1000.0)
        return (time.perf_counter() - t) * 1000.0

    warm = frame()  # texture upload, shader compilation, fixed point's tables
    cpu.clear()
    times = [frame() for _ in range(frames)]
    rgb = numpy_support.vtk_to_numpy(pixels).reshape(height, width, 3)[::-1].astype(np.float32)
    out = {"mapper": MAPPERS[kind], "warmup_ms": warm, "ms": statistics.median(times),
           "frames_ms": times, "cpu_ms": statistics.median(cpu), "frames_cpu_ms": cpu,
           "gl_renderer": gl_renderer(win)}
    if kind == "fixed":
        out["threads"] = mapper.GetNumberOfThreads()
    win.Finalize()
    image = rgb / 255.0
    if mode == "mip":
        image = image.mean(axis=2)
    return out, image


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nifti", required=True, help="level 0 from `lightbox-ingest extract`")
    ap.add_argument("--scene", required=True, action="append",
                    help="Lightbox scene JSON (pinhole camera); repeat for several, but see "
                         "the note on one process per scene")
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--mappers", default="gpu,fixed")
    ap.add_argument("--frames", type=int, default=5, help="timed frames after one warm-up")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    vol, vox2lps = bc.read_nifti(args.nifti)
    for scene_path in args.scene:
        scene_path = pathlib.Path(scene_path)
        scene = json.loads(scene_path.read_text())
        mode = scene.get("mode", "dvr")
        if mode not in ("dvr", "mip"):
            bc.fail(f"vtk_mappers: {scene_path}: mode {mode} has no VTK counterpart here")
        model = np.array(scene.get("model", {}).get("matrix", np.eye(4).reshape(-1)),
                         dtype=np.float64).reshape(4, 4)
        vox2world = model @ vox2lps
        unit_mm = bc.voxel_mm(vox2world)
        step_mm = scene.get("quality", {}).get("step_voxels", 0.5) * unit_mm
        img, place, spacing = make_image(vol, vox2world)
        report = {"scene": scene_path.name, "mode": mode, "width": args.width,
                  "height": args.height, "frames": args.frames, "step_mm": step_mm,
                  "opacity_unit_distance_mm": unit_mm, "spacing": spacing,
                  "scalar_type": img.GetScalarTypeAsString(),
                  "vtk": vtk.vtkVersion.GetVTKVersion(), "mappers": {}}
        for kind in args.mappers.split(","):
            stats, image = render_mapper(kind, img, place, scene, mode, args.width,
                                         args.height, args.frames, unit_mm, step_mm)
            np.save(out / f"{scene_path.stem}.vtk-{kind}.npy", image)
            report["mappers"][kind] = stats
            print(f"vtk {kind} {scene_path.stem}: {stats['ms']:.1f} ms median of "
                  f"{args.frames} (warm-up {stats['warmup_ms']:.0f} ms, "
                  f"{stats['gl_renderer']})", flush=True)
        bc.dump_json(out / f"{scene_path.stem}.vtk.json", report)
        del img


if __name__ == "__main__":
    main()
