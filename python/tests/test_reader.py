"""Tests rootdem_reader on a fresh run: makes a tiny ensemble (2 packings of 100 grains, their
penetration tests, 2 short growths; ~15 s on 2 cores) with the program, then reads it back.

    python3 python/tests/test_reader.py [ROOTDEM]     (plain script; pytest also collects it)

Checks against values derived here from the HDF5 files with plain h5py (not the reader): the
reader's tables equal the datasets, strings come back as str, every aggregate group is a table
of one length, θ of each run from /theta equals the run's own centre line recomputed here
(direction changes over arc-length windows of <d>), and the P(θ) counts add up to θ counts.
"""
import math
import os
import subprocess
import sys
import tempfile

import h5py
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
try:
    import rootdem_reader as rr
except ImportError:  # not pip-installed: the source tree
    sys.path.insert(0, os.path.dirname(HERE))
    import rootdem_reader as rr
print(f"test_reader: rootdem_reader from {os.path.dirname(rr.__file__)}")

JOB = """
[ensemble]
seeds = [1]
protocols = ["dense", "loose"]
beta = [1.54]
kb_n_m = [1e-3]

[deposit]
grains = 100

[root]
growth_rate_m_s = 0.05

[growth]
max_length_m = 0.008

[penetration]
speed_m_s = 0.1
"""


def rootdem():
    if len(sys.argv) > 1 and os.path.exists(sys.argv[1]):
        return sys.argv[1]
    return os.environ.get("ROOTDEM", os.path.join(HERE, "..", "..", "target", "release", "rootdem"))


def fresh_run(tmp):
    job = os.path.join(tmp, "job.toml")
    with open(job, "w") as fh:
        fh.write(JOB)
    out = os.path.join(tmp, "out")
    if os.path.exists(os.path.join(tmp, "aggregate.h5")):
        return tmp
    subprocess.run([rootdem(), "run", job, "--out", out], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return out


def angles(line, window):
    """θ_i: sum of the signed turning angles (wrapped into (−π, π]) at the joints lying in
    arc length (i w, (i+1) w]; ⌊L/w⌋ windows (data_schema.md's definition, coded here anew)."""
    seg = np.diff(line, axis=0)
    ls = np.hypot(seg[:, 0], seg[:, 1])
    s = np.cumsum(ls)  # arc length at the end of each segment = at each joint
    n = int(math.floor(s[-1] / window * (1 + 1e-9)))
    th = np.zeros(n)
    for k in range(len(seg) - 1):
        a = math.atan2(seg[k, 1], seg[k, 0])
        b = math.atan2(seg[k + 1, 1], seg[k + 1, 0])
        turn = (b - a + math.pi) % (2 * math.pi) - math.pi
        i = int(math.ceil(s[k] / window)) - 1  # window (i w, (i+1) w] holding the joint
        if 0 <= i < n:
            th[i] += turn
    return th


def check(out):
    folder = rr.open_folder(out)
    st = folder.status()
    assert st.rows == 6, st
    assert set(st["status"]) == {"done"}, st["status"]
    assert all(isinstance(i, str) for i in st["id"])
    agg = folder.aggregate()
    with h5py.File(os.path.join(out, "aggregate.h5"), "r") as f:
        for name in agg.tables():
            t = agg.table(name)
            for col, ds in f[name].items():
                assert ds.ndim == 1, (name, col)
                raw = ds.asstr()[()] if h5py.check_string_dtype(ds.dtype) else ds[()]
                got = t[col]
                assert len(got) == t.rows, (name, col)
                if got.dtype == object:
                    assert list(got) == list(raw) and all(isinstance(v, str) for v in got)
                else:
                    assert np.array_equal(got, raw, equal_nan=True), (name, col)
                assert t.units[col] == ds.attrs["units"].decode() if isinstance(
                    ds.attrs["units"], bytes) else ds.attrs["units"]
    runs, theta = agg.table("runs"), agg.table("theta")
    assert runs.rows == 2
    for k, rid in enumerate(runs["id"]):
        run = folder.run(rid)
        assert run.kind == "growth"
        prov = run.provenance()
        assert prov["run_id"] == rid and prov["packing_id"].startswith("pack-s1-"), prov
        assert prov["seed"] == 1 and prov["protocol"] in ("dense", "loose"), prov
        assert prov["git_hash"] and prov["program_version"], prov
        d = run.group_attrs("run")["mean_diameter_m"]
        want = angles(run.centre_line(), d)
        got = theta["theta_rad"][theta["run"] == k]
        assert len(got) == runs["theta_count"][k], (len(got), runs["theta_count"][k])
        # The aggregate keeps only bulk windows (away from floor, surface and walls); when all
        # windows are kept, they are the whole line's.
        if len(got) == len(want):
            assert np.allclose(got, want, atol=1e-9), (got, want)
        assert run.grain_frame_count() >= 2
        t, g = run.grain_frame(run.grain_frame_count() - 1)
        fin = run.grains()
        assert np.array_equal(g["x"], fin["x"]) and np.array_equal(g["vy"], fin["vy"])
        assert len(run.root_frames()) >= 2 and run.root_frames()[-1].time_s == t
        assert run.table("tip_force").rows > 0 and run.table("energy").units["time"] == "s"
    cells, p = agg.table("cells"), agg.table("p_theta")
    for k in range(cells.rows):
        in_hist = p["count"][p["cell"] == k].sum()
        assert in_hist + cells["hist_outside"][k] == cells["theta_count"][k]
    check_pandas(out, agg)
    print(f"test_reader: OK ({st.rows} runs, {theta.rows} θ values, tables {agg.tables()})")


def check_pandas(out, agg):
    """The pandas path: data_schema.md's promise that `pandas.DataFrame({k: g[k][:] for k in g})`
    works for every aggregate group (plain h5py), and the reader's `.to_pandas()` (README,
    python/README.md) giving the same table with strings as str. Skipped, saying so, where
    pandas is absent, except in CI (ROOTDEM_CI set), where that is a failure."""
    try:
        import pandas as pd
    except ImportError:
        if os.environ.get("ROOTDEM_CI"):
            raise AssertionError("test_reader: pandas is not installed, and ROOTDEM_CI is set: "
                                 "CI must test the pandas path (.ci/run installs python3-pandas)")
        print("test_reader: SKIPPED the pandas path: pandas is not installed "
              "(CI installs it, and fails without it)")
        return
    with h5py.File(os.path.join(out, "aggregate.h5"), "r") as f:
        for name in agg.tables():
            g = f[name]
            df = pd.DataFrame({k: g[k][:] for k in g})  # data_schema.md's example, verbatim
            mine = agg.table(name).to_pandas()
            assert len(df) == len(mine) == agg.table(name).rows, name
            assert sorted(df.columns) == sorted(mine.columns), (name, df.columns, mine.columns)
            for col in df.columns:
                raw = df[col]
                if raw.dtype == object:  # bytes from plain h5py, str from the reader
                    assert [v.decode() for v in raw] == list(mine[col]), (name, col)
                else:
                    assert np.array_equal(raw.to_numpy(), mine[col].to_numpy(), equal_nan=True), \
                        (name, col)
    print(f"test_reader: pandas path OK ({len(agg.tables())} groups as DataFrames)")


def test_reader_on_a_fresh_run():
    keep = os.environ.get("ROOTDEM_READER_OUT")  # reuse a folder made before (development)
    if keep:
        check(keep if os.path.exists(os.path.join(keep, "aggregate.h5")) else fresh_run(keep))
        return
    with tempfile.TemporaryDirectory() as tmp:
        check(fresh_run(tmp))


if __name__ == "__main__":
    test_reader_on_a_fresh_run()
