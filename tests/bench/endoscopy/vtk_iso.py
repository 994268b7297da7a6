#!/usr/bin/python3
"""@brief VTK's iso-surface peers on a Lightbox endoscopy scene: vtkGPUVolumeRayCastMapper in
iso-surface blend mode, or vtkFlyingEdges3D + vtkPolyDataMapper, at the scene's foreground
threshold; median warm frame time and the first hit's distance along each pixel's ray in mm.

  xvfb-run -a -s "-screen 0 1024x768x24" /usr/bin/python3 tests/bench/endoscopy/vtk_iso.py \
      --nifti level0.nii --scene scene.json --mapper gpu-iso|flying-edges --out DIR

One process per mapper (see tests/bench/render/vtk_mappers.py on VTK 9.1 state across windows).
Writes DIR/<label>.npy (float32 depth in mm, row 0 at the top, -1 where nothing is hit) and
DIR/<label>.json. The endoscope camera must be pinhole-equivalent (view angle 0, no
distortion): fov_deg is then VTK's (vertical) view angle on the square image.
"""
import argparse
import json
import pathlib
import statistics
import sys
import time

import numpy as np

sys.dont_write_bytecode = True
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "render"))
import bench_common as bc  # noqa: E402
import vtk_mappers as vm  # noqa: E402

import vtk  # noqa: E402
from vtk.util import numpy_support  # noqa: E402


def depth_to_mm(z, cam, width, height):
    """Window depth [0, 1] (row 0 at the top) -> distance from the eye along the pixel's ray
    in mm: unproject each pixel centre through VTK's own projection; -1 where z = 1 (no hit)."""
    m = cam.GetCompositeProjectionTransformMatrix(width / height, -1, 1)
    M = np.array([[m.GetElement(r, c) for c in range(4)] for r in range(4)])
    inv = np.linalg.inv(M)
    j, i = np.mgrid[0:height, 0:width]
    x = 2.0 * (i + 0.5) / width - 1.0
    y = 1.0 - 2.0 * (j + 0.5) / height  # row 0 at the top
    ndc = np.stack([x, y, 2.0 * z - 1.0, np.ones_like(x)], axis=-1).reshape(-1, 4)
    p = ndc @ inv.T
    p = p[:, :3] / p[:, 3:4]
    d = np.linalg.norm(p - np.array(cam.GetPosition()), axis=1).reshape(height, width)
    return np.where(z < 1.0, d, -1.0).astype(np.float32)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nifti", required=True)
    ap.add_argument("--scene", required=True)
    ap.add_argument("--mapper", required=True, choices=["gpu-iso", "flying-edges"])
    ap.add_argument("--size", type=int, default=512)
    ap.add_argument("--frames", type=int, default=5)
    ap.add_argument("--step-voxels", type=float, default=0.5,
                    help="gpu-iso sample distance in voxels (Lightbox's default step is 0.5)")
    ap.add_argument("--label", help="output file stem (default: the mapper)")
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    scene = json.loads(pathlib.Path(a.scene).read_text())
    cam_s = scene["camera"]
    if cam_s.get("view_angle_deg", 0) != 0 or any(
            v != 0 for v in cam_s.get("distortion", {}).values()):
        bc.fail("vtk_iso: the endoscope camera is not pinhole-equivalent")
    threshold = float(scene["foreground"]["threshold"])
    vol, vox2lps = bc.read_nifti(a.nifti)
    img, place, spacing = vm.make_image(vol, vox2lps)
    step_mm = a.step_voxels * bc.voxel_mm(vox2lps)
    label = a.label or a.mapper
    W = H = a.size

    ren = vtk.vtkRenderer()
    ren.SetBackground(0.0, 0.0, 0.0)
    report = {"mapper": label, "threshold": threshold, "size": W, "frames": a.frames,
              "vtk": vtk.vtkVersion.GetVTKVersion(), "scalar_type": img.GetScalarTypeAsString()}
    if a.mapper == "gpu-iso":
        mapper = vtk.vtkGPUVolumeRayCastMapper()
        mapper.SetInputData(img)
        mapper.SetBlendModeToIsoSurface()
        mapper.SetAutoAdjustSampleDistances(0)
        mapper.SetLockSampleDistanceToInputSpacing(0)
        mapper.SetSampleDistance(step_mm)
        mapper.SetUseJittering(0)
        prop = vtk.vtkVolumeProperty()
        prop.ShadeOff()
        prop.SetInterpolationTypeToLinear()
        prop.GetIsoSurfaceValues().SetValue(0, threshold)
        color = vtk.vtkColorTransferFunction()
        color.AddRGBPoint(threshold, 1.0, 1.0, 1.0)
        opacity = vtk.vtkPiecewiseFunction()
        opacity.AddPoint(-1e6, 1.0)
        opacity.AddPoint(1e6, 1.0)
        prop.SetColor(color)
        prop.SetScalarOpacity(opacity)
        volume = vtk.vtkVolume()
        volume.SetMapper(mapper)
        volume.SetProperty(prop)
        volume.SetUserMatrix(place)
        ren.AddVolume(volume)
        report["sample_distance_mm"] = step_mm
    else:
        t = time.perf_counter()
        fe = vtk.vtkFlyingEdges3D()
        fe.SetInputData(img)
        fe.SetValue(0, threshold)
        fe.ComputeNormalsOn()
        fe.Update()
        report["extraction_ms"] = (time.perf_counter() - t) * 1000.0
        report["triangles"] = fe.GetOutput().GetNumberOfPolys()
        mapper = vtk.vtkPolyDataMapper()
        mapper.SetInputConnection(fe.GetOutputPort())
        mapper.ScalarVisibilityOff()
        actor = vtk.vtkActor()
        actor.SetMapper(mapper)
        actor.SetUserMatrix(place)
        ren.AddActor(actor)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetMultiSamples(0)
    win.SetSize(W, H)
    win.AddRenderer(ren)
    c = ren.GetActiveCamera()
    c.SetPosition(*cam_s["eye"])
    c.SetFocalPoint(*cam_s["look_at"])
    c.SetViewUp(*cam_s["up"])
    c.OrthogonalizeViewUp()
    c.SetViewAngle(float(cam_s["fov_deg"]))
    ren.ResetCameraClippingRange()
    near, far = c.GetClippingRange()
    c.SetClippingRange(min(near, 0.5), far)  # the eye sits inside the volume's bounds
    ren.SetAutomaticLightCreation(1)

    pixels = vtk.vtkUnsignedCharArray()

    def frame():
        c.Modified()
        t = time.perf_counter()
        win.Render()
        win.GetPixelData(0, 0, W - 1, H - 1, 1, pixels, 0)  # waits for the GPU (glFinish)
        return (time.perf_counter() - t) * 1000.0

    report["warmup_ms"] = frame()
    times = [frame() for _ in range(a.frames)]
    report["ms"] = statistics.median(times)
    report["frames_ms"] = times
    report["clipping_range"] = list(c.GetClippingRange())
    report["gl_renderer"] = vm.gl_renderer(win)
    zarr = vtk.vtkFloatArray()
    win.GetZbufferData(0, 0, W - 1, H - 1, zarr)
    z = numpy_support.vtk_to_numpy(zarr).reshape(H, W)[::-1].astype(np.float64)
    report["depth_source"] = "z-buffer"
    if a.mapper == "gpu-iso" and not np.any(z < 1.0):
        # This mapper leaves the z-buffer alone; RenderToImage exports its first-hit depth.
        mapper.RenderToImageOn()
        win.Render()
        dimg = vtk.vtkImageData()
        mapper.GetDepthImage(dimg)
        dims = dimg.GetDimensions()
        d = numpy_support.vtk_to_numpy(dimg.GetPointData().GetScalars()).astype(np.float64)
        d = d.reshape(dims[1], dims[0], -1)[..., 0]
        z = d[::-1] / (255.0 if d.max() > 1.0 else 1.0)
        report["depth_source"] = "RenderToImage depth texture %s" % dimg.GetScalarTypeAsString()
    depth = depth_to_mm(z, c, W, H)
    np.save(out / f"{label}.npy", depth)
    report["hit_pixels"] = int(np.count_nonzero(depth >= 0))
    bc.dump_json(out / f"{label}.json", report)
    print(f"vtk {label}: {report['ms']:.1f} ms median of {a.frames} "
          f"(warm-up {report['warmup_ms']:.0f} ms, {report['gl_renderer']}, "
          f"{report['depth_source']})", flush=True)
    win.Finalize()


if __name__ == "__main__":
    main()
