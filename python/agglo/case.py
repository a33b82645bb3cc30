"""Reading a case folder: summary.json, series.h5, fragments.csv and the ParaView frames."""
import base64
import csv
import functools
import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

_TYPES = {"Float64": np.float64, "Float32": np.float32, "Int64": np.int64, "Int32": np.int32, "UInt8": np.uint8,
          "UInt64": np.uint64}


def _decode_binary(text, dtype, header=np.uint64):
    """A VTK XML inline binary array: the byte count base64-encoded on its own, then the bytes."""
    text = "".join(text.split())
    head = int(np.dtype(header).itemsize)
    head_chars = 4 * ((head + 2) // 3)
    count = int(np.frombuffer(base64.b64decode(text[:head_chars])[:head], header)[0])
    return np.frombuffer(base64.b64decode(text[head_chars:])[:count], dtype)


@dataclass
class Frame:
    """One saved frame: `particles` (point arrays and "points", N x 3) and `bonds` (cell arrays and
    "connectivity", M x 2, particle indices), as numpy arrays."""
    time: float
    particles: dict = field(default_factory=dict)
    bonds: dict = field(default_factory=dict)


def load_frame(path):
    """The arrays of one .vtu frame agglo wrote (inline base64; VTK's readers read it too)."""
    root = ET.parse(path).getroot()
    if root.get("header_type", "UInt32") != "UInt64":
        raise ValueError(f"{path}: not an agglo frame (UInt64 headers expected)")
    arrays = {}
    piece = root.find("UnstructuredGrid/Piece")
    for section in ("PointData", "CellData", "Points", "Cells"):
        node = piece.find(section)
        if node is None:
            continue
        for a in node.findall("DataArray"):
            if a.get("format") != "binary":
                raise ValueError(f"{path}: array {a.get('Name')} is not inline binary (a frame of an older agglo?)")
            values = _decode_binary(a.text or "", _TYPES[a.get("type")])
            k = int(a.get("NumberOfComponents", "1"))
            arrays[a.get("Name").lower() if section == "Points" else a.get("Name")] = \
                values.reshape(-1, k) if k > 1 else values
    if "connectivity" in arrays and "types" in arrays and np.all(arrays["types"] == 3):
        arrays["connectivity"] = arrays["connectivity"].reshape(-1, 2)  # VTK_LINE cells: bonds
    return arrays


def _read_pvd(path):
    if not Path(path).exists():
        return []
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), Path(path).parent / d.get("file")) for d in root.iter("DataSet")]


def _read_csv(path):
    """A CSV with a header as a dict of numpy columns (numbers where every field is one; an empty
    field is NaN: a value undefined by nature, such as a one-particle fragment's sphericity)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(line for line in f if not line.startswith("#")))
    header, body = rows[0], rows[1:]
    out = {}
    for k, name in enumerate(header):
        column = [r[k] if k < len(r) else "" for r in body]
        try:
            out[name] = np.array([float(x) if x != "" else np.nan for x in column])
        except ValueError:
            out[name] = np.array(column, dtype=object)
    return out


class Case:
    """An agglo case folder, read lazily: `summary`, `series` (+ `series_units`), `fragments`,
    `frames` (time, particles file, bonds file) and `frame(k)`."""

    def __init__(self, folder):
        self.folder = Path(folder)
        if not (self.folder / "summary.json").exists():
            raise FileNotFoundError(f"{self.folder}: no summary.json (not an agglo case folder)")

    @property
    def summary(self):
        return json.loads((self.folder / "summary.json").read_text())

    @functools.cached_property
    def _series_h5(self):
        """series.h5 read once: (columns, their units, the root attributes)."""
        import h5py

        def text(v):
            return v.decode() if isinstance(v, bytes) else str(v)
        with h5py.File(self.folder / "series.h5", "r") as f:
            g = f["series"]
            return ({k: g[k][:] for k in g}, {k: text(g[k].attrs.get("units", "")) for k in g},
                    {k: text(v) for k, v in f.attrs.items()})

    @property
    def series(self):
        """/series of series.h5: name -> 1-D numpy array (one row per sample)."""
        return self._series_h5[0]

    @property
    def series_units(self):
        return self._series_h5[1]

    @property
    def provenance(self):
        """The root attributes of series.h5 (version, commit, command line, config hash, ...)."""
        return self._series_h5[2]

    @property
    def fragments(self):
        """fragments.csv (the final frame's fragments) as name -> numpy column."""
        return _read_csv(self.folder / "fragments.csv")

    @property
    def fragment_history(self):
        """/fragment_history of series.h5: every saved frame's fragments, one row per fragment and
        frame (time, fragment_id, particles, mass, equivalent_diameter, velocity_x/y/z,
        parent_fragment, -1 at the first frame), as name -> numpy column."""
        import h5py
        with h5py.File(self.folder / "series.h5", "r") as f:
            g = f["fragment_history"]
            return {k: g[k][:] for k in g}

    @property
    def impacts(self):
        """impacts.csv of a repeated impact ([impact] impacts > 1) as name -> numpy column, one
        row per impact; None for a single impact. Impact N >= 2 has its own folder, `impact_folder(N)`."""
        path = self.folder / "impacts.csv"
        return _read_csv(path) if path.exists() else None

    def impact_folder(self, n):
        """The folder of impact n: the case folder for 1, impacts/impact_n/ after it."""
        return self.folder if n == 1 else self.folder / "impacts" / f"impact_{n}"

    @property
    def frames(self):
        """[(time, particles .vtu, bonds .vtu)] in the order saved."""
        p = _read_pvd(self.folder / "particles.pvd")
        b = dict(_read_pvd(self.folder / "bonds.pvd"))
        return [(t, f, b.get(t)) for t, f in p]

    def frame(self, k=-1):
        t, particles, bonds = self.frames[k]
        return Frame(t, load_frame(particles), load_frame(bonds) if bonds is not None else {})

    def as_frame(self, what="series"):
        """`series`, `fragments` or `fragment_history` as a pandas DataFrame (pandas must be installed)."""
        import pandas as pd
        return pd.DataFrame({"series": lambda: self.series, "fragments": lambda: self.fragments,
                             "fragment_history": lambda: self.fragment_history}[what]())


def load_case(folder):
    return Case(folder)
