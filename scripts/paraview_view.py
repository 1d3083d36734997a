"""Shows a growth run in ParaView as the paper draws it: each grain a filled disk of its outer
radius, coloured by the contact force on it, and the root a band of its radius R_r, in a 2D
view fitted to the soil. The XDMF sidecars alone give the grains as points (XDMF has no disk
cell); this script adds the glyphs a user would otherwise set up by hand.

    pvbatch scripts/paraview_view.py RUN/growth.h5 --png OUT.png [--step K] [--size W H]
    pvbatch scripts/paraview_view.py RUN/growth.h5 --state OUT.pvsm

--png renders time step K (default: the last) to OUT.png; --state writes a ParaView state file
that the GUI opens with File > Load State, every time step playable (it names the run by its
absolute path: written again after the run folder moves).
On a machine without a display: `xvfb-run -a -s "-screen 0 1024x768x24 +extension GLX" pvbatch ...`.
The run's radii are read from the HDF5 file (h5py), the rest from its sidecar growth.xmf.
"""
import os
import sys

import h5py
from paraview import simple

#: Background of the view (RGB in [0, 1]); the coverage check in check_paraview.py reads it.
BACKGROUND = (1.0, 1.0, 1.0)
#: The root's colour.
ROOT_COLOUR = (0.1, 0.6, 0.1)


def soil_bounds(h5):
    """(x0, x1, y0, y1) of the grains' disks in the run's first grain frame (else /grains), m."""
    r = h5["grains/radius"][:]
    pos = h5["grain_frames/position"][0] if "grain_frames" in h5 else h5["grains/position"][:]
    x, y = pos[:, 0], pos[:, 1]
    return (x - r).min(), (x + r).max(), (y - r).min(), (y + r).max()


def fit_camera(view, bounds, size):
    """A parallel 2D camera looking down −z at the box `bounds`, the box fitted in `size` px
    with a 2 % margin. Returns the scale, px per m, and the centre (m) the image is centred on."""
    x0, x1, y0, y1 = bounds
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    half_h = 1.02 * max(0.5 * (y1 - y0), 0.5 * (x1 - x0) * size[1] / size[0])
    view.CameraParallelProjection = 1
    view.CameraPosition = [cx, cy, 1.0]
    view.CameraFocalPoint = [cx, cy, 0.0]
    view.CameraViewUp = [0.0, 1.0, 0.0]
    view.CameraParallelScale = half_h
    return size[1] / (2.0 * half_h), (cx, cy)


def build(h5_path, view, show_root=True, scalar_bar=True):
    """Builds the pipeline of one growth run in `view`: grains as disks, and the root unless
    `show_root` is false. Returns (time steps in s, soil bounds in m)."""
    h5_path = os.path.abspath(h5_path)
    with h5py.File(h5_path, "r") as h5:
        root_radius_m = float(h5["root"].attrs["radius_m"])
        bounds = soil_bounds(h5)
    xmf = os.path.splitext(h5_path)[0] + ".xmf"
    # One reader per kind of grid (ExtractBlock finds no block of this reader's temporal output
    # in ParaView 5.11): each time step's grids are `grains`, `grains[k]` and `root`, `root[k]`.
    grains = simple.XDMFReader(FileNames=[xmf])
    names = list(grains.GridStatus)  # every grid, all selected by default
    grains.GridStatus = [n for n in names if n.split("[")[0] == "grains"]

    # ParaView's "Point Gaussian" representation draws each point as a filled circle whose
    # radius is the `radius` array itself (no scale function): exact disks, cheap at 10^6 grains.
    shown = simple.Show(grains, view)
    shown.SetRepresentationType("Point Gaussian")
    shown.ShaderPreset = "Plain circle"
    shown.ScaleByArray = 1
    shown.SetScaleArray = ["POINTS", "radius"]
    shown.UseScaleFunction = 0
    shown.GaussianRadius = 1.0
    simple.ColorBy(shown, ("POINTS", "contact_force"))
    lut = simple.GetColorTransferFunction("contact_force")
    lut.ApplyPreset("Viridis (matplotlib)", True)
    shown.SetScalarBarVisibility(view, scalar_bar)
    if scalar_bar:
        bar = simple.GetScalarBar(lut, view)
        bar.Title = "contact force sum (N)"
        bar.ComponentTitle = ""
        bar.TitleColor = bar.LabelColor = [0.0, 0.0, 0.0]

    if show_root:
        root = simple.XDMFReader(FileNames=[xmf])
        root.GridStatus = [n for n in names if n.split("[")[0] == "root"]
        band = simple.Tube(Input=simple.ExtractSurface(Input=simple.MergeBlocks(Input=root)))
        band.Radius = root_radius_m
        band.NumberofSides = 16
        band_shown = simple.Show(band, view)
        band_shown.ColorArrayName = ["POINTS", ""]
        band_shown.AmbientColor = ROOT_COLOUR
        band_shown.DiffuseColor = ROOT_COLOUR

    view.Background = list(BACKGROUND)
    if hasattr(view, "UseColorPaletteForBackground"):
        view.UseColorPaletteForBackground = 0
    view.OrientationAxesVisibility = 0
    view.InteractionMode = "2D"
    return list(grains.TimestepValues or [0.0]), bounds


def show(h5_path, view, step=-1, show_root=True, scalar_bar=True):
    """Builds the run in `view` at time step `step`, the soil fitted to the view. Returns
    (time shown in s, px per m, image centre in m)."""
    times, bounds = build(h5_path, view, show_root, scalar_bar)
    t = times[step]
    # Through the animation scene, not the view alone: a saved state keeps the scene's time.
    scene = simple.GetAnimationScene()
    scene.UpdateAnimationUsingDataTimeSteps()
    scene.AnimationTime = t
    view.ViewTime = t
    simple.Render(view)  # the first render resets the camera: fit it after
    if scalar_bar:  # room on the right for the colour bar, off the soil
        bounds = (bounds[0], bounds[1] + 0.25 * (bounds[1] - bounds[0]), bounds[2], bounds[3])
    scale, centre = fit_camera(view, bounds, view.ViewSize)
    simple.Render(view)
    return t, scale, centre


def render_png(h5_path, png, step=-1, size=(800, 800), show_root=True, scalar_bar=True):
    """Renders time step `step` of the run to `png` in a new view of `size` px. Returns (time
    shown in s, px per m, image centre in m)."""
    view = simple.CreateView("RenderView")
    view.ViewSize = list(size)
    shown = show(h5_path, view, step, show_root, scalar_bar)
    simple.SaveScreenshot(png, view, ImageResolution=list(size), TransparentBackground=0)
    return shown


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    h5_path, args = argv[1], argv[2:]
    opts = {"--png": None, "--state": None, "--step": "-1"}
    size = [800, 800]
    i = 0
    while i < len(args):
        if args[i] == "--size" and i + 2 < len(args):
            size = [int(args[i + 1]), int(args[i + 2])]
            i += 3
        elif args[i] in opts and i + 1 < len(args):
            opts[args[i]] = args[i + 1]
            i += 2
        else:
            sys.exit(f"paraview_view: unknown or incomplete option {args[i]!r}\n{__doc__}")
    if not (opts["--png"] or opts["--state"]):
        sys.exit("paraview_view: give --png OUT.png and/or --state OUT.pvsm")
    view = simple.GetActiveViewOrCreate("RenderView")
    view.ViewSize = size
    t, _, _ = show(h5_path, view, int(opts["--step"]))
    if opts["--png"]:
        simple.SaveScreenshot(opts["--png"], view, ImageResolution=size, TransparentBackground=0)
        print(f"paraview_view: t = {t:.6g} s rendered to {opts['--png']}", flush=True)
    if opts["--state"]:
        simple.SaveState(opts["--state"])
        print(f"paraview_view: state written to {opts['--state']} (File > Load State in ParaView)", flush=True)


if __name__ == "__main__":
    # Lines flushed as printed, and os._exit at the end: pvbatch under Xvfb sometimes aborts
    # while tearing its render windows down, after the work is done.
    main(sys.argv)
    sys.stdout.flush()
    os._exit(0)
