#!/usr/bin/env python3
"""Growth steps of paired runs: REF (folders joined by "+") against NEW, both run folders.

Usage: growth_steps.py REF1+REF2 NEW. A growth file's /run `steps` continues its packing's
step counter, so the packing's steps (its /state `step`) are subtracted."""
import h5py, glob, os, sys, statistics
def packing_steps(folder, pid):
    if isinstance(pid, bytes):
        pid = pid.decode()
    # The packing is in the folder or, taken over by --reuse from a sibling, beside it.
    parent = os.path.dirname(os.path.abspath(folder))
    for d in glob.glob(f"{folder}/runs/{pid}/packing.h5") + glob.glob(f"{parent}/*/runs/{pid}/packing.h5"):
        with h5py.File(d) as h:
            return int(h["state"].attrs["step"])
    raise SystemExit(f"no packing {pid}")


def steps(folder):
    out = {}
    for f in glob.glob(f"{folder}/runs/grow-*/growth.h5"):
        with h5py.File(f) as h:
            r = h["run"].attrs
            if int(r.get("done", 0)):
                # The soil's step counter and clock continue the packing's: subtract its steps.
                p0 = packing_steps(folder, r["packing_id"])
                out[os.path.basename(os.path.dirname(f))] = (int(r["steps"]) - p0, float(r["wall_time_s"]))
    return out
ref = {}
for d in sys.argv[1].split("+"):
    ref.update(steps(d))
new = steps(sys.argv[2])
common = sorted(set(ref) & set(new))
ratios = [ref[k][0] / new[k][0] for k in common]
print(len(common), "pairs; steps ref/new: sum", round(sum(ref[k][0] for k in common) / sum(new[k][0] for k in common), 3),
      "median", round(statistics.median(ratios), 3), "min", round(min(ratios), 3), "max", round(max(ratios), 3))
