#!/usr/bin/env python3
"""Reads a rootdem packing with plain h5py (no rootdem code) and prints a summary.

Usage: read_packing.py PACKING.h5 [FIGURE.png]
With a figure path, draws the grains (outer radius) coloured by speed.
"""
import sys
import h5py
import numpy as np

path = sys.argv[1]
with h5py.File(path, "r") as f:
    assert f.attrs["program"] == "rootdem", "not a rootdem file"
    pos = f["grains/position"][...]
    r = f["grains/radius"][...]
    ri = f["grains/inner_radius"][...]
    vel = f["grains/velocity"][...]
    pairs = f["contacts/pairs"][...]
    units = f["grains/position"].attrs["units"]
    phi = f["results"].attrs.get("packing_fraction", float("nan"))
    print(f"{path}: schema {f.attrs['schema_version']}, {len(r)} grains, {len(pairs)} contacts, "
          f"positions in {units}, mean outer diameter {2e3 * r.mean():.3f} mm, "
          f"gap {2e3 * (r - ri).mean():.3f} mm, phi = {phi:.4f}")
if len(sys.argv) > 2:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle
    fig, ax = plt.subplots(figsize=(6, 6))
    pc = PatchCollection([Circle(p * 1e3, rr * 1e3) for p, rr in zip(pos, r)], cmap="viridis")
    pc.set_array(np.hypot(vel[:, 0], vel[:, 1]))
    ax.add_collection(pc)
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    fig.colorbar(pc, label="speed (m/s)")
    fig.savefig(sys.argv[2], dpi=100)
