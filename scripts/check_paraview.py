"""Opens a growth run's ParaView sidecars with ParaView's own readers and checks them.

Run with pvpython (under xvfb-run on a machine without a display):

    xvfb-run -a pvpython scripts/check_paraview.py RUN/growth.h5

Checks, for growth.xmf with the classic "Xdmf Reader" and growth.xdmf with Xdmf3ReaderS:
at least 3 time steps, strictly increasing; at every step a grains block (N points with
radius, velocity, contact_force) and a root block (2 points per element); at every step the
grain positions equal /grain_frames/position of that frame and the root's points equal the
root frame of the same time in the HDF5 file (read with h5py); grains move between the first
and last steps and the root grows. Exits non-zero with the reason on the first failure.
"""
import os
import sys

import h5py
import numpy as np
from paraview import servermanager as sm
from paraview import simple
from vtk.util.numpy_support import vtk_to_numpy


def fail(msg):
    print("check_paraview: FAIL: " + msg)
    sys.exit(1)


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
        f"{n} grains and the root ({first[1]} -> {last[1]} elements) in each"
    )


def main():
    if len(sys.argv) != 2:
        fail("usage: pvpython check_paraview.py RUN/growth.h5")
    h5_path = os.path.abspath(sys.argv[1])
    stem = os.path.splitext(h5_path)[0]
    with h5py.File(h5_path, "r") as h5:
        # Absolute paths: the Xdmf3 readers resolve the HDF5 name wrongly for a bare file name.
        check("XDMFReader (growth.xmf)", simple.XDMFReader(FileNames=[stem + ".xmf"]), h5)
        check("Xdmf3ReaderS (growth.xdmf)", simple.Xdmf3ReaderS(FileName=[stem + ".xdmf"]), h5)
    print("check_paraview: OK")


main()
