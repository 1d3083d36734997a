#!/usr/bin/env python3
"""Compare two rootdem ensemble output folders bitwise (used by scripts/slurm/test-local.sh).

    python3 scripts/slurm/compare_folders.py DIR_A DIR_B

Checks that both folders hold the same runs (runs/<id>/), each with the same result files
(*.h5 except checkpoint.h5 and checkpoint.h5.prev, which an unfinished run leaves and a finished
one deletes), and that every pair of result files is identical: the same groups and datasets, every
dataset the same dtype, shape and bytes (NaN-safe: raw bytes are compared), every attribute of
every object the same value and type. Excluded, because they hold wall-clock data: attributes
named `wall_time_s` (in /results, /run, ...), the root attribute `checksum_fnv1a64` (a checksum
of everything in the file, wall times included), the /checkpoint group, and in aggregate.h5 the
`wall_time_s` columns. aggregate.h5 is compared as well when both folders have one.
Every run must also be `done` in the folders' manifests (manifest*.json, merged: `done` wins).
Exits 0 when all is equal, 1 with a list of the differences otherwise.
"""
import glob
import json
import os
import sys

import h5py
import numpy as np

SKIP_ATTRS = {"wall_time_s", "checksum_fnv1a64"}
SKIP_OBJECTS = {"checkpoint"}  # top-level groups
SKIP_DATASETS = {"wall_time_s"}  # dataset basenames (aggregate tables)


def as_bytes(value):
    """A canonical byte form of an attribute or dataset value, with its type."""
    if isinstance(value, (bytes, str)):
        return type(value).__name__, value.encode() if isinstance(value, str) else value
    a = np.asarray(value)
    if a.dtype.kind == "O":  # variable-length strings
        return "O" + str(a.shape), repr([x.decode() if isinstance(x, bytes) else x for x in a.ravel()]).encode()
    return str(a.dtype) + str(a.shape), a.tobytes()


def compare_attrs(name, a, b, diffs):
    ka = {k for k in a.attrs.keys() if k not in SKIP_ATTRS}
    kb = {k for k in b.attrs.keys() if k not in SKIP_ATTRS}
    if ka != kb:
        diffs.append(f"{name}: attributes differ: only in A {sorted(ka - kb)}, only in B {sorted(kb - ka)}")
    for k in sorted(ka & kb):
        va, vb = a.attrs[k], b.attrs[k]
        if as_bytes(va) != as_bytes(vb):
            diffs.append(f"{name}: attribute {k}: {va!r} != {vb!r}")


def compare_files(fa, fb, label, diffs):
    with h5py.File(fa, "r") as a, h5py.File(fb, "r") as b:
        compare_attrs(f"{label}:/", a, b, diffs)

        def objects(f):
            out = {}

            def visit(name, obj):
                top = name.split("/")[0]
                base = name.split("/")[-1]
                if top in SKIP_OBJECTS:
                    return
                if isinstance(obj, h5py.Dataset) and base in SKIP_DATASETS:
                    return
                out[name] = obj

            f.visititems(visit)
            return out

        oa, ob = objects(a), objects(b)
        if set(oa) != set(ob):
            diffs.append(
                f"{label}: objects differ: only in A {sorted(set(oa) - set(ob))}, only in B {sorted(set(ob) - set(oa))}"
            )
        n = 0
        for name in sorted(set(oa) & set(ob)):
            x, y = oa[name], ob[name]
            if type(x) is not type(y):
                diffs.append(f"{label}:/{name}: group in one file, dataset in the other")
                continue
            compare_attrs(f"{label}:/{name}", x, y, diffs)
            if isinstance(x, h5py.Dataset):
                n += 1
                if x.dtype != y.dtype or x.shape != y.shape:
                    diffs.append(f"{label}:/{name}: dtype/shape {x.dtype}{x.shape} != {y.dtype}{y.shape}")
                    continue
                dx, dy = x[()], y[()]
                if x.dtype.names:  # compound table: drop wall-clock columns
                    keep = [c for c in x.dtype.names if c not in SKIP_DATASETS]
                    dx, dy = dx[keep], dy[keep]
                if as_bytes(dx) != as_bytes(dy):
                    diffs.append(f"{label}:/{name}: data differ")
        return n


def manifest_status(d):
    status = {}
    for m in sorted(glob.glob(os.path.join(d, "manifest*.json"))):
        with open(m) as f:
            for rid, e in json.load(f).get("entries", {}).items():
                if status.get(rid) != "done":
                    status[rid] = e.get("status")
    return status


def result_files(d):
    out = {}
    for p in glob.glob(os.path.join(d, "runs", "*", "*.h5")):
        rel = os.path.relpath(p, d)
        out[rel] = p
    return out


def main():
    if len(sys.argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    da, db = sys.argv[1:]
    diffs = []
    runs_a = sorted(os.listdir(os.path.join(da, "runs")))
    runs_b = sorted(os.listdir(os.path.join(db, "runs")))
    if runs_a != runs_b:
        diffs.append(f"run folders differ: only in A {sorted(set(runs_a) - set(runs_b))}, only in B {sorted(set(runs_b) - set(runs_a))}")
    for d in (da, db):
        st = manifest_status(d)
        notdone = {r: s for r, s in st.items() if s != "done"}
        if notdone:
            diffs.append(f"{d}: runs not done: {notdone}")
        if sorted(st) != sorted(runs_a):
            diffs.append(f"{d}: manifest runs {sorted(st)} != run folders {runs_a}")
    for d in (da, db):
        left = glob.glob(os.path.join(d, "runs", "*", "checkpoint.h5*"))
        if left:
            diffs.append(f"{d}: checkpoints left behind by finished runs: {left}")
    fa, fb = result_files(da), result_files(db)
    if set(fa) != set(fb):
        diffs.append(f"result files differ: only in A {sorted(set(fa) - set(fb))}, only in B {sorted(set(fb) - set(fa))}")
    files = datasets = 0
    for rel in sorted(set(fa) & set(fb)):
        datasets += compare_files(fa[rel], fb[rel], rel, diffs)
        files += 1
    agg_a, agg_b = os.path.join(da, "aggregate.h5"), os.path.join(db, "aggregate.h5")
    if os.path.exists(agg_a) and os.path.exists(agg_b):
        datasets += compare_files(agg_a, agg_b, "aggregate.h5", diffs)
        files += 1
    elif os.path.exists(agg_a) != os.path.exists(agg_b):
        diffs.append("aggregate.h5 exists in only one folder")
    if diffs:
        print(f"compare_folders: {len(diffs)} differences between {da} and {db}:")
        for d in diffs:
            print("  " + d)
        return 1
    if files == 0:
        print("compare_folders: no result files found", file=sys.stderr)
        return 1
    print(
        f"compare_folders: identical: {len(runs_a)} runs, {files} files, {datasets} datasets "
        f"(attributes wall_time_s and the /checkpoint group excluded)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
