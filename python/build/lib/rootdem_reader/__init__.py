"""Read rootdem output into tables: folders, run files and aggregate.h5 (layout: data_schema.md).

A :class:`Table` is a dict of column name -> 1-D numpy array (strings decoded to ``str``) with
the columns' units in ``.units``; ``.to_pandas()`` makes a DataFrame when pandas is installed.
"""
import csv
import glob
import json
import os

import h5py
import numpy as np

__all__ = ["Table", "Folder", "RunFile", "Aggregate", "open_folder", "open_run", "open_aggregate"]
__version__ = "0.1.0"


def _decode(ds):
    """A dataset as a numpy array, variable-length strings as str."""
    if h5py.check_string_dtype(ds.dtype) is not None:
        return np.array(ds.asstr()[()], dtype=object)
    return ds[()]


def _attrs(obj):
    """HDF5 attributes as a plain dict (bytes decoded, 1-element arrays unwrapped)."""
    out = {}
    for k, v in obj.attrs.items():
        if isinstance(v, bytes):
            v = v.decode()
        elif isinstance(v, np.ndarray) and v.shape == ():
            v = v.item()
        elif isinstance(v, np.generic):
            v = v.item()
        out[k] = v
    return out


class Table(dict):
    """Columns of equal length: name -> 1-D numpy array; ``units`` name -> unit string;
    ``rows`` the number of rows."""

    def __init__(self, columns=(), units=None):
        super().__init__(columns)
        self.units = dict(units or {})
        lengths = {len(v) for v in self.values()}
        if len(lengths) > 1:
            raise ValueError(f"columns of different lengths {sorted(lengths)}")

    @property
    def rows(self):
        """Number of rows (``len(table)`` is the number of columns, as for any dict)."""
        return len(next(iter(self.values()))) if dict.__len__(self) else 0

    @classmethod
    def from_group(cls, g):
        cols, units = {}, {}
        for name, ds in g.items():
            if not isinstance(ds, h5py.Dataset):
                continue
            cols[name] = _decode(ds)
            u = ds.attrs.get("units")
            units[name] = u.decode() if isinstance(u, bytes) else u
        return cls(cols, units)

    def where(self, mask):
        """The rows where the boolean array ``mask`` is true."""
        return Table({k: v[mask] for k, v in self.items()}, self.units)

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame({k: v for k, v in self.items()})


class RunFile:
    """A rootdem HDF5 file (growth, penetration, packing, state, checkpoint, study)."""

    def __init__(self, path):
        self.path = os.fspath(path)
        with h5py.File(self.path, "r") as f:
            self.attrs = _attrs(f)
        if self.attrs.get("program") != "rootdem":
            raise ValueError(f"{self.path}: not a rootdem file")
        self.kind = self.attrs.get("file_kind")

    def _file(self):
        return h5py.File(self.path, "r")

    def group_attrs(self, name):
        """Attributes of a group, e.g. ``"run"``, ``"results"``, ``"parameters"``."""
        with self._file() as f:
            return _attrs(f[name]) if name in f else {}

    def table(self, name):
        """The 1-D datasets of a group as a Table (e.g. ``"tip_force"``, ``"energy"``)."""
        with self._file() as f:
            g = f[name]
            cols = {k: d for k, d in g.items() if isinstance(d, h5py.Dataset) and d.ndim == 1}
            n = max((d.shape[0] for d in cols.values()), default=0)
            same = {k: d for k, d in cols.items() if d.shape[0] == n}
            return Table(
                {k: _decode(d) for k, d in same.items()},
                {k: _attrs(d).get("units") for k, d in same.items()},
            )

    def provenance(self):
        """Who made the file: root attributes and the run's id, seed, protocol and packing."""
        keys = ("program", "program_version", "git_hash", "file_kind", "source", "run_id",
                "seed", "protocol", "packing_id", "schema_version")
        out = {k: self.attrs[k] for k in keys if k in self.attrs}
        run = self.group_attrs("run")
        for k in ("run_id", "seed", "protocol", "packing_id"):
            if k not in out and k in run:
                out[k] = run[k]
        return out

    def grains(self):
        """Final grain state: x, y, vx, vy, radius, inner_radius, angular_velocity (m, m/s, rad/s)."""
        with self._file() as f:
            g = f["grains"]
            pos, vel = g["position"][()], g["velocity"][()]
            cols = {"x": pos[:, 0], "y": pos[:, 1], "vx": vel[:, 0], "vy": vel[:, 1]}
            for k in ("radius", "inner_radius", "angular_velocity"):
                if k in g:
                    cols[k] = g[k][()]
        units = {"x": "m", "y": "m", "vx": "m/s", "vy": "m/s", "radius": "m",
                 "inner_radius": "m", "angular_velocity": "rad/s"}
        return Table(cols, {k: units[k] for k in cols})

    def grain_frame_count(self):
        with self._file() as f:
            return int(f["grain_frames"].attrs["count"]) if "grain_frames" in f else 0

    def grain_frame(self, k):
        """Grain frame k: time_s (one value) and a Table x, y, vx, vy, contact_force_n, radius."""
        with self._file() as f:
            gf = f["grain_frames"]
            t = float(gf["time"][k])
            pos, vel = gf["position"][k], gf["velocity"][k]
            cols = {"x": pos[:, 0], "y": pos[:, 1], "vx": vel[:, 0], "vy": vel[:, 1],
                    "contact_force_n": gf["contact_force"][k], "radius": f["grains/radius"][()]}
        return t, Table(cols, {"x": "m", "y": "m", "vx": "m/s", "vy": "m/s",
                               "contact_force_n": "N", "radius": "m"})

    def root_elements(self):
        """Final root elements: base_x, base_y, end_x, end_y, angle_rad, length_m."""
        with self._file() as f:
            el = f["root/elements"]
            b, e = el["base"][()], el["end"][()]
            cols = {"base_x": b[:, 0], "base_y": b[:, 1], "end_x": e[:, 0], "end_y": e[:, 1]}
            for name, key in (("angle_rad", "angle"), ("length_m", "length")):
                if key in el:
                    cols[name] = el[key][()]
            return Table(cols)

    def root_frames(self):
        """One Table per root frame (base/end points of its elements), with ``.time_s``."""
        out = []
        with self._file() as f:
            fr = f["root/frames"]
            off, t = fr["offset"][()], fr["time"][()]
            b, e = fr["base"][()], fr["end"][()]
            for k in range(len(t)):
                s = slice(int(off[k]), int(off[k + 1]))
                tab = Table({"base_x": b[s, 0], "base_y": b[s, 1], "end_x": e[s, 0],
                             "end_y": e[s, 1]})
                tab.time_s = float(t[k])
                out.append(tab)
        return out

    def centre_line(self):
        """The grown centre line as an N×2 array: bases of elements 1.. and the tip (m)."""
        r = self.root_elements()
        x = np.append(r["base_x"][1:], r["end_x"][-1])
        y = np.append(r["base_y"][1:], r["end_y"][-1])
        return np.column_stack([x, y])


class Aggregate(RunFile):
    """DIR/aggregate.h5: every group a table."""

    def tables(self):
        with self._file() as f:
            return [k for k, v in f.items() if isinstance(v, h5py.Group)]

    def table(self, name):
        with self._file() as f:
            return Table.from_group(f[name])


class Folder:
    """An output folder of ``rootdem run JOB --out DIR``."""

    def __init__(self, path):
        self.path = os.fspath(path)
        if not os.path.isdir(os.path.join(self.path, "runs")):
            raise ValueError(f"{self.path}: no runs/ folder (not a rootdem output folder)")

    def _manifests(self):
        files = sorted(glob.glob(os.path.join(self.path, "manifest*.json")))
        out = {}
        for p in files:
            with open(p) as fh:
                for rid, e in json.load(fh).get("entries", {}).items():
                    old = out.get(rid)
                    # Merge as the program does: a done entry wins, else the latest change.
                    if old is None or (old["status"] != "done" and (
                            e["status"] == "done"
                            or e.get("updated_unix_s", 0) >= old.get("updated_unix_s", 0))):
                        out[rid] = e
        return out

    def status(self):
        """One row per run of the merged manifests: id, kind, status, reason, wall_time_s."""
        m = self._manifests()
        ids = sorted(m)
        col = lambda k, d="": np.array([m[i].get(k, d) for i in ids], dtype=object)
        return Table({"id": np.array(ids, dtype=object), "kind": col("kind"),
                      "status": col("status"), "reason": col("reason"),
                      "wall_time_s": np.array([float(m[i].get("wall_time_s", 0.0)) for i in ids])},
                     {"wall_time_s": "s"})

    def run_ids(self, kind=None):
        t = self.status()
        return [i for i, k in zip(t["id"], t["kind"]) if kind is None or k == kind]

    def run(self, run_id):
        """The result file of a run (its growth.h5, penetration.h5 or packing.h5)."""
        d = os.path.join(self.path, "runs", run_id)
        for name in ("growth.h5", "penetration.h5", "packing.h5"):
            if os.path.exists(os.path.join(d, name)):
                return RunFile(os.path.join(d, name))
        raise FileNotFoundError(f"{d}: no result file (run not done?)")

    def aggregate(self):
        return Aggregate(os.path.join(self.path, "aggregate.h5"))

    def summary(self):
        """summary.csv as a Table (numbers as float where every value parses)."""
        with open(os.path.join(self.path, "summary.csv"), newline="") as fh:
            rows = list(csv.DictReader(fh))
        cols = {}
        for k in rows[0].keys() if rows else []:
            vals = [r[k] for r in rows]
            try:
                cols[k] = np.array([float(v) for v in vals])
            except ValueError:
                cols[k] = np.array(vals, dtype=object)
        return Table(cols)


def open_folder(path):
    return Folder(path)


def open_run(path):
    return RunFile(path)


def open_aggregate(path):
    return Aggregate(path)
