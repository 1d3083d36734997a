"""Opens a growth run's ParaView sidecars with ParaView's own readers and checks them.

Run with pvbatch (under xvfb-run with GLX on a machine without a display):

    xvfb-run -a -s "-screen 0 1024x768x24 +extension GLX" pvbatch scripts/check_paraview.py RUN/growth.h5

Checks, for growth.xmf with the classic "Xdmf Reader" and growth.xdmf with Xdmf3ReaderS:
at least 3 time steps, strictly increasing; at every step a grains block (N points with
radius, velocity, contact_force) and a root block (2 points per element); at every step the
grain positions equal /grain_frames/position of that frame and the root's points equal the
root frame of the same time in the HDF5 file (read with h5py); grains move between the first
and last steps and the root grows.

Then the picture of scripts/paraview_view.py, against the disks rasterised here from the HDF5
file on the same pixel grid: the grains alone (last step) cover the pixels of their disks
(intersection over union >= 0.95, covered area within 3 % of the disks'), which points or
coarse polygons would not; with the root, the root's colour covers the pixels of its band (the
union of its elements' capsules of radius R_r, rasterised here: IoU >= 0.6, area within 25 %); the state file it writes loads in a fresh session and
renders the same picture. Exits non-zero with the reason on the first failure.
"""
import os
import sys

import tempfile

import h5py
import numpy as np
from paraview import servermanager as sm
from paraview import simple
from vtkmodules.vtkIOImage import vtkPNGReader
from vtk.util.numpy_support import vtk_to_numpy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import paraview_view  # noqa: E402  (the script under test, beside this one)


def fail(msg):
    print("check_paraview: FAIL: " + msg, flush=True)
    os._exit(1)  # see main()


def blocks(data):
    """(grains, root) vtkUnstructuredGrids of one step, told apart by their point arrays."""
    grains = root = None
    it = data.NewIterator()
    it.InitTraversal()
    while not it.IsDoneWithTraversal():
        b = it.GetCurrentDataObject()
        if b.GetPointData().HasArray("radius"):
            grains = b
        elif b.GetCellData().HasArray("element"):
            root = b
        it.GoToNextItem()
    return grains, root


def check(reader_name, reader, h5):
    times = list(reader.TimestepValues or [])
    if len(times) < 3:
        fail(f"{reader_name}: {len(times)} time steps, expected at least 3")
    if any(b <= a for a, b in zip(times, times[1:])):
        fail(f"{reader_name}: time steps not strictly increasing: {times}")
    gf = h5["grain_frames"]
    g_time = gf["time"][:]
    g_root = gf["root_frame"][:]
    fr = h5["root/frames"]
    off = fr["offset"][:]
    n = int(h5["grains"].attrs["count"])
    first = last = None
    for t in times:
        reader.UpdatePipeline(t)
        grains, root = blocks(sm.Fetch(reader))
        if grains is None or root is None:
            fail(f"{reader_name}: step t = {t:.6g} s lacks the grains or the root block")
        k = int(np.argmin(np.abs(g_time - t)))
        if abs(g_time[k] - t) > 1e-9 * max(1.0, abs(t)):
            fail(f"{reader_name}: step t = {t:.6g} s is no grain frame time")
        if grains.GetNumberOfPoints() != n:
            fail(f"{reader_name}: {grains.GetNumberOfPoints()} grain points, expected {n}")
        for a in ("velocity", "contact_force", "inner_radius"):
            if not grains.GetPointData().HasArray(a):
                fail(f"{reader_name}: grains lack the point array {a}")
        xy = vtk_to_numpy(grains.GetPoints().GetData())[:, :2]
        if not np.allclose(xy, gf["position"][k], rtol=0, atol=1e-12):
            fail(f"{reader_name}: grain positions at t = {t:.6g} s differ from /grain_frames/position[{k}]")
        f = int(g_root[k])
        ne = int(off[f + 1] - off[f])
        if root.GetNumberOfCells() != ne:
            fail(f"{reader_name}: root at t = {t:.6g} s has {root.GetNumberOfCells()} elements, frame {f} has {ne}")
        pts = vtk_to_numpy(root.GetPoints().GetData())[:, :2]
        want = np.empty((2 * ne, 2))
        want[0::2] = fr["base"][off[f]:off[f + 1]]
        want[1::2] = fr["end"][off[f]:off[f + 1]]
        if not np.allclose(pts, want, rtol=1e-12, atol=1e-15):
            fail(f"{reader_name}: root points at t = {t:.6g} s differ from /root/frames frame {f}")
        last = (xy.copy(), ne)
        if first is None:
            first = last
    if np.allclose(first[0], last[0], rtol=0, atol=1e-9):
        fail(f"{reader_name}: grains do not move between the first and last steps")
    if last[1] <= first[1]:
        fail(f"{reader_name}: the root does not grow ({first[1]} -> {last[1]} elements)")
    print(
        f"check_paraview: {reader_name}: {len(times)} steps t = {times[0]:.4g}..{times[-1]:.4g} s, "
        f"{n} grains and the root ({first[1]} -> {last[1]} elements) in each",
        flush=True,
    )


def read_png(path):
    """RGB in [0, 1], row 0 at the top."""
    r = vtkPNGReader()
    r.SetFileName(path)
    r.Update()
    w, h, _ = r.GetOutput().GetDimensions()
    rgb = vtk_to_numpy(r.GetOutput().GetPointData().GetScalars()).reshape(h, w, -1)[::-1]
    return rgb[:, :, :3] / 255.0


def pixel_grid(size, scale, centre):
    """World x (1 row) and y (1 column) of the pixel centres of an image, m."""
    cols = np.arange(size[0]) + 0.5 - 0.5 * size[0]
    rows = np.arange(size[1]) + 0.5 - 0.5 * size[1]
    return centre[0] + cols[None, :] / scale, centre[1] - rows[:, None] / scale


def disk_mask(h5, t, x, y):
    """Pixels inside a grain's disk at grain frame time t."""
    k = int(np.argmin(np.abs(h5["grain_frames/time"][:] - t)))
    inside = np.zeros((y.shape[0], x.shape[1]), bool)
    for (cx, cy), r in zip(h5["grain_frames/position"][k], h5["grains/radius"][:]):
        inside |= (x - cx) ** 2 + (y - cy) ** 2 < r * r
    return inside, k


def check_picture(h5_path, h5, work):
    """paraview_view's picture against the disks and the root band computed from the file."""
    size = (600, 600)
    png = os.path.join(work, "grains.png")
    t, scale, centre = paraview_view.render_png(h5_path, png, -1, size, False, False)
    ink = np.abs(read_png(png) - np.array(paraview_view.BACKGROUND)).max(axis=2) > 0.25
    x, y = pixel_grid(size, scale, centre)
    want, k = disk_mask(h5, t, x, y)
    iou = (ink & want).sum() / max(1, (ink | want).sum())
    ratio = ink.sum() / max(1, want.sum())
    # A pixel counts as ink from about a quarter of coverage, so each disk's edge may add up to
    # a quarter pixel of ink along its perimeter: small disks in pixels (a 1500-grain box at 600
    # px has radii of ~7 px) get a wider band than the demo's ~12 px disks.
    r_px = h5["grains/radius"][:] * scale
    tol = max(0.03, 0.25 * (2 * np.pi * r_px).sum() / (np.pi * r_px**2).sum())
    if iou < 0.95 or abs(ratio - 1) > tol:
        fail(f"paraview_view: grains cover other pixels than their disks: IoU {iou:.3f} (>= 0.95), area ratio {ratio:.3f} (1 +- {tol:.3f})")

    png = os.path.join(work, "run.png")
    _, scale, _ = paraview_view.render_png(h5_path, png, -1, size, True, False)
    rgb = read_png(png)
    green = (rgb[:, :, 0] < 0.2) & (rgb[:, :, 2] < 0.2) & (rgb[:, :, 1] > 0.3)
    band = root_mask(h5, k, x, y)
    root_iou = (green & band).sum() / max(1, (green | band).sum())
    root_ratio = green.sum() / max(1, band.sum())
    if root_iou < 0.6 or abs(root_ratio - 1) > 0.25:
        fail(
            f"paraview_view: root covers {green.sum()} px, its band {band.sum()} px: IoU {root_iou:.2f} "
            f"(>= 0.6), area ratio {root_ratio:.2f} (1 +- 0.25)"
        )

    print(
        f"check_paraview: paraview_view: disks IoU {iou:.3f}, area ratio {ratio:.3f} (1 +- {tol:.3f}); root "
        f"band IoU {root_iou:.2f}, area ratio {root_ratio:.2f}",
        flush=True,
    )


def root_mask(h5, k, x, y):
    """Pixels within R_r of the root's centre line (the union of its elements' capsules) in the
    root frame of grain frame k: a root that curls over itself or leaves the view covers less
    than 2 R_r L, so the band is rasterised, as the disks are."""
    f = int(h5["grain_frames/root_frame"][k])
    off = h5["root/frames/offset"][:]
    base = h5["root/frames/base"][off[f]:off[f + 1]]
    end = h5["root/frames/end"][off[f]:off[f + 1]]
    r = float(h5["root"].attrs["radius_m"])
    inside = np.zeros((y.shape[0], x.shape[1]), bool)
    for (ax, ay), (bx, by) in zip(base, end):
        dx, dy = bx - ax, by - ay
        t = np.clip(((x - ax) * dx + (y - ay) * dy) / max(dx * dx + dy * dy, 1e-300), 0.0, 1.0)
        inside |= (x - ax - t * dx) ** 2 + (y - ay - t * dy) ** 2 < r * r
    return inside


def check_state(state, png):
    """The state file of paraview_view.py renders, in a fresh session, the picture it drew."""
    simple.LoadState(state)
    view = simple.GetActiveView()
    ref = read_png(png)
    again = os.path.splitext(png)[0] + "-state.png"
    size = [ref.shape[1], ref.shape[0]]
    simple.SaveScreenshot(again, view, ImageResolution=size, TransparentBackground=0)
    same = (np.abs(read_png(again) - ref).max(axis=2) < 0.1).mean()
    if same < 0.99:
        fail(f"paraview_view: the saved state renders another picture ({1 - same:.1%} of pixels differ)")
    print(f"check_paraview: state file renders the same picture ({same:.1%} of pixels)", flush=True)
    print("check_paraview: OK", flush=True)


def main():
    if len(sys.argv) == 4 and sys.argv[1] == "--state":
        return check_state(sys.argv[2], sys.argv[3])
    if len(sys.argv) != 2:
        fail("usage: pvbatch check_paraview.py RUN/growth.h5 | --state RUN.pvsm RUN.png")
    h5_path = os.path.abspath(sys.argv[1])
    stem = os.path.splitext(h5_path)[0]
    with h5py.File(h5_path, "r") as h5:
        # Absolute paths: the Xdmf3 readers resolve the HDF5 name wrongly for a bare file name.
        check("XDMFReader (growth.xmf)", simple.XDMFReader(FileNames=[stem + ".xmf"]), h5)
        check("Xdmf3ReaderS (growth.xdmf)", simple.Xdmf3ReaderS(FileName=[stem + ".xdmf"]), h5)
        with tempfile.TemporaryDirectory() as work:
            check_picture(h5_path, h5, work)
    print("check_paraview: OK", flush=True)


# Each line is flushed as it is printed, and the process ends with os._exit: pvbatch under
# Xvfb sometimes aborts while tearing its render windows down (GLXBadContext), which must
# neither lose the lines printed nor turn a finished check into a crash.
main()
sys.stdout.flush()
os._exit(0)
