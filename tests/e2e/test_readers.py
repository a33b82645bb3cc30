#!/usr/bin/python3
"""End-to-end tests of the ParaView frames with other people's readers: meshio, VTK's Python
reader, and Debian 12's own ParaView 5.11 (and scripts/paraview-case.py under its pvpython).

Run by ctest with AGGLO set to the built binary. One small run (a 201-sphere lattice ball, four
frames) is shared by every test. The ParaView tests need Debian's ParaView unpacked in
$PARAVIEW_PREFIX (default /opt/paraview-debian, see ../shared/tools/paraview-open) and are
skipped where it is absent (CI); rendering needs a DISPLAY or Xvfb (Debian package xvfb)."""
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import unittest
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
AGGLO = os.environ.get("AGGLO", str(ROOT / "build" / "app" / "agglo"))
MAKE_LATTICE = ROOT / "scripts" / "make-lattice"
PARAVIEW_CASE = ROOT / "scripts" / "paraview-case"
COAL = ROOT / "configs" / "materials" / "coal_published.toml"  # fixed: not moved by calibration
PARAVIEW_PREFIX = Path(os.environ.get("PARAVIEW_PREFIX", "/opt/paraview-debian"))
PVPYTHON = PARAVIEW_PREFIX / "root" / "usr" / "bin" / "pvpython"
PARAVIEW_OPEN = ROOT.parent / "shared" / "tools" / "paraview-open"
HAVE_PARAVIEW = PVPYTHON.is_file() and os.access(PVPYTHON, os.X_OK)
NO_PARAVIEW = "Debian's ParaView is not unpacked in %s (no %s)" % (PARAVIEW_PREFIX, PVPYTHON)

# Rendering is off screen: no test may need a display.
ENV = {k: v for k, v in os.environ.items() if k != "DISPLAY"}

POINT_ARRAYS = {"id": 1, "radius": 1, "mass": 1, "velocity": 3, "angular_velocity": 3, "displacement": 3,
                "fragment_id": 1}
CELL_ARRAYS = {"intact": 1, "normal_force": 1, "shear_force": 1, "tensile_stress": 1, "shear_stress": 1,
               "failure_mode": 1, "break_time": 1}

# the e2e suite's small lattice-ball case, with four frames of each kind
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_cli import BASE_CASE  # noqa: E402

CASE = BASE_CASE + "frame_interval = 4e-5\n"


class Run:
    """One small run in a fresh temporary folder: a lattice ball, a case file, `agglo run`."""

    def __init__(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)
        csv = self.dir / "ball.csv"
        subprocess.run([sys.executable, str(MAKE_LATTICE), "0.5e-3", "3.2e-3", str(csv)], check=True,
                       capture_output=True)
        self.particles = len(csv.read_text().splitlines()) - 1
        case = self.dir / "case.toml"
        case.write_text(CASE.replace("@COAL@", str(COAL)))
        self.out = self.dir / "out"  # fresh: does not exist yet
        self.result = subprocess.run([AGGLO, "run", str(case), "--out", str(self.out)], capture_output=True,
                                     text=True, env=ENV)
        summary = self.out / "summary.json"
        self.summary = json.loads(summary.read_text()) if summary.exists() else {}

    def frames(self, kind):
        """(time, path) of every DataSet of KIND.pvd, in order."""
        root = ET.parse(self.out / f"{kind}.pvd").getroot()
        return [(float(d.get("timestep")), self.out / d.get("file")) for d in root.iter("DataSet")]

    def close(self):
        self.tmp.cleanup()


RUN = None


def setUpModule():
    global RUN
    RUN = Run()


def tearDownModule():
    if RUN is not None:
        RUN.close()


def read_with_vtk(path):
    """Points, connectivity (cells x points per cell), cell types and named arrays through VTK."""
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkXMLUnstructuredGridReader()
    r.SetFileName(str(path))
    r.Update()
    if r.GetErrorCode() != 0:
        raise RuntimeError("VTK could not read %s" % path)
    g = r.GetOutput()
    cells = g.GetCells()
    offsets = vtk_to_numpy(cells.GetOffsetsArray())
    connectivity = vtk_to_numpy(cells.GetConnectivityArray())
    per_cell = set(np.diff(offsets).tolist())
    assert len(per_cell) <= 1, "cells of mixed size in %s" % path
    width = per_cell.pop() if per_cell else 1
    arrays = {}
    for data in (g.GetPointData(), g.GetCellData()):
        for i in range(data.GetNumberOfArrays()):
            arrays[data.GetArrayName(i)] = vtk_to_numpy(data.GetArray(i))
    return {
        "points": vtk_to_numpy(g.GetPoints().GetData()),
        "connectivity": connectivity.reshape(-1, width),
        "cell_types": vtk_to_numpy(g.GetCellTypesArray()),
        "point_arrays": {g.GetPointData().GetArrayName(i) for i in range(g.GetPointData().GetNumberOfArrays())},
        "cell_arrays": {g.GetCellData().GetArrayName(i) for i in range(g.GetCellData().GetNumberOfArrays())},
        "arrays": arrays,
    }


class RunCompleted(unittest.TestCase):
    def test_the_run_completed_with_frames(self):
        self.assertEqual(RUN.result.returncode, 0, RUN.result.stderr)
        self.assertEqual(RUN.summary["status"], "completed")
        self.assertEqual(RUN.summary["particles"], RUN.particles)
        # 0, 4e-5, 8e-5 and the end (1.2e-4 s): four frames of each kind, every one listed
        for kind in ("particles", "bonds"):
            listed = sorted(p.name for _, p in RUN.frames(kind))
            on_disk = sorted(p.name for p in (RUN.out / "frames").glob(f"{kind}_*.vtu"))
            self.assertEqual(listed, on_disk, kind)
            self.assertEqual(len(listed), 4, kind)
        self.assertGreater(RUN.summary["bonds_broken"], 0, "a 20 m/s impact should break bonds")


class Meshio(unittest.TestCase):
    """meshio (python3-meshio) reads every frame as VTK's own reader does, value for value."""

    def check_same_as_vtk(self, path, mesh, cell_type, cells, arrays):
        ref = read_with_vtk(path)
        self.assertEqual(mesh.points.shape, (RUN.particles, 3))
        np.testing.assert_array_equal(mesh.points, ref["points"])
        self.assertEqual(len(mesh.cells), 1)
        self.assertEqual(mesh.cells[0].type, cell_type)
        self.assertEqual(mesh.cells[0].data.shape, (cells, 1 if cell_type == "vertex" else 2))
        np.testing.assert_array_equal(mesh.cells[0].data, ref["connectivity"])
        self.assertTrue((ref["cell_types"] == (1 if cell_type == "vertex" else 3)).all())  # VTK_VERTEX, VTK_LINE
        data = mesh.point_data if cell_type == "vertex" else {k: v[0] for k, v in mesh.cell_data.items()}
        n = RUN.particles if cell_type == "vertex" else cells
        self.assertEqual(set(data), set(arrays))
        self.assertEqual(ref["point_arrays" if cell_type == "vertex" else "cell_arrays"], set(arrays))
        for name, components in arrays.items():
            a = data[name]
            # meshio keeps NumberOfComponents: a scalar array comes back as (n, 1)
            self.assertIn(a.shape, [(n, components)] if components > 1 else [(n,), (n, 1)], name)
            b = ref["arrays"][name]
            self.assertEqual(a.dtype, b.dtype, name)
            np.testing.assert_array_equal(a.reshape(b.shape), b, err_msg="%s of %s" % (name, path.name))
        return data

    def test_every_particle_frame(self):
        import meshio
        frames = RUN.frames("particles")
        for t, path in frames:
            with self.subTest(frame=path.name):
                mesh = meshio.read(str(path))
                data = self.check_same_as_vtk(path, mesh, "vertex", RUN.particles, POINT_ARRAYS)
                self.assertEqual(data["id"].ravel().tolist(), list(range(RUN.particles)))
                self.assertTrue((data["radius"] > 0).all() and (data["mass"] > 0).all())
        # the first frame is the specimen at rest relative to its impact velocity: one fragment,
        # no displacement; the last has moved and broken up
        first, last = meshio.read(str(frames[0][1])), meshio.read(str(frames[-1][1]))
        self.assertEqual(np.abs(first.point_data["displacement"]).max(), 0.0)
        self.assertEqual(set(first.point_data["fragment_id"].ravel().tolist()), {0})
        self.assertGreater(np.abs(last.point_data["displacement"]).max(), 0.0)
        self.assertEqual(len(set(last.point_data["fragment_id"].ravel().tolist())),
                         RUN.summary["fragment_count"] + RUN.summary["debris_count"])

    def test_every_bond_frame(self):
        import meshio
        s = RUN.summary
        frames = RUN.frames("bonds")
        for t, path in frames:
            with self.subTest(frame=path.name):
                mesh = meshio.read(str(path))
                data = self.check_same_as_vtk(path, mesh, "line", s["bonds_initial"], CELL_ARRAYS)
                intact, mode = data["intact"].ravel(), data["failure_mode"].ravel()
                self.assertTrue(((intact == 1) == (mode == 0)).all())
                self.assertTrue(((data["break_time"].ravel() < 0) == (intact == 1)).all())
                self.assertTrue((data["break_time"].ravel() <= t).all())
        last = {k: v[0].ravel() for k, v in meshio.read(str(frames[-1][1])).cell_data.items()}
        self.assertEqual(int(last["intact"].sum()), s["bonds_initial"] - s["bonds_broken"])
        self.assertEqual(int((last["failure_mode"] == 1).sum()), s["bonds_broken_tensile"])
        self.assertEqual(int((last["failure_mode"] == 2).sum()), s["bonds_broken_shear"])


def paraview_env():
    lib = PARAVIEW_PREFIX / "root" / "usr" / "lib" / "x86_64-linux-gnu"
    return {**ENV, "LD_LIBRARY_PATH": "%s:%s" % (lib, lib / "paraview-5.11"),
            "PYTHONPATH": str(PARAVIEW_PREFIX / "root" / "usr" / "lib" / "python3" / "dist-packages")}


# Every time step of a .pvd, through ParaView's PVD reader: points, cells and each array's range.
STEPS_SCRIPT = """
import json, sys
from paraview.simple import PVDReader
out = {}
for f in sys.argv[1:]:
    r = PVDReader(FileName=f)
    steps = []
    for t in r.TimestepValues:
        r.UpdatePipeline(t)
        i = r.GetDataInformation()
        ranges = {}
        for data in (r.PointData, r.CellData):
            for name in data.keys():
                a = data[name]
                ranges[name] = [list(a.GetRange(c)) for c in range(a.GetNumberOfComponents())]
        steps.append({"time": t, "points": i.GetNumberOfPoints(), "cells": i.GetNumberOfCells(), "ranges": ranges})
    out[f] = steps
print("STEPS " + json.dumps(out))
"""


@unittest.skipUnless(HAVE_PARAVIEW, NO_PARAVIEW)
class DebianParaView(unittest.TestCase):
    """Debian 12's ParaView 5.11 opens the series: every step, every point, every array."""

    def paraview_open(self, pvd):
        if not PARAVIEW_OPEN.is_file():
            self.skipTest("no %s" % PARAVIEW_OPEN)
        r = subprocess.run([str(PARAVIEW_OPEN), str(pvd)], capture_output=True, text=True, env=ENV, timeout=120)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        seen = {}
        for key in ("steps", "points", "point arrays", "cell arrays"):
            m = re.search(r"^%s ?(.*)$" % key, r.stdout, re.M)
            self.assertIsNotNone(m, "%s missing from paraview-open's output:\n%s" % (key, r.stdout))
            seen[key] = m.group(1).split()
        return seen

    def test_paraview_open_particles(self):
        seen = self.paraview_open(RUN.out / "particles.pvd")
        self.assertEqual(int(seen["steps"][0]), len(RUN.frames("particles")))
        self.assertEqual(int(seen["points"][0]), RUN.summary["particles"])
        self.assertEqual(sorted(seen["point arrays"]), sorted(POINT_ARRAYS))
        self.assertEqual(seen["cell arrays"], [])

    def test_paraview_open_bonds(self):
        seen = self.paraview_open(RUN.out / "bonds.pvd")
        self.assertEqual(int(seen["steps"][0]), len(RUN.frames("bonds")))
        self.assertEqual(int(seen["points"][0]), RUN.summary["particles"])
        self.assertEqual(sorted(seen["cell arrays"]), sorted(CELL_ARRAYS))
        self.assertEqual(seen["point arrays"], [])

    def test_every_step_has_the_values_vtk_reads(self):
        files = [str(RUN.out / "particles.pvd"), str(RUN.out / "bonds.pvd")]
        r = subprocess.run([str(PVPYTHON), "--force-offscreen-rendering", "-c", STEPS_SCRIPT, *files],
                           capture_output=True, text=True, env=paraview_env(), timeout=120)
        self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
        line = [l for l in r.stdout.splitlines() if l.startswith("STEPS ")]
        self.assertEqual(len(line), 1, r.stdout + r.stderr)
        got = json.loads(line[0][len("STEPS "):])
        for f, kind in zip(files, ("particles", "bonds")):
            frames = RUN.frames(kind)
            steps = got[f]
            self.assertEqual([s["time"] for s in steps], [t for t, _ in frames], kind)
            for step, (t, path) in zip(steps, frames):
                ref = read_with_vtk(path)
                self.assertEqual(step["points"], RUN.summary["particles"], path.name)
                self.assertEqual(step["cells"], len(ref["cell_types"]), path.name)
                self.assertEqual(set(step["ranges"]), set(ref["arrays"]), path.name)
                for name, a in ref["arrays"].items():
                    a = a.reshape(len(a), -1).astype(np.float64)
                    want = [[a[:, c].min(), a[:, c].max()] for c in range(a.shape[1])]
                    self.assertEqual(step["ranges"][name], want, "%s of %s" % (name, path.name))


@unittest.skipUnless(HAVE_PARAVIEW, NO_PARAVIEW)
class ParaViewCase(unittest.TestCase):
    """scripts/paraview-case (scripts/paraview-case.py under Debian's pvpython) draws the case."""

    def test_screenshot_and_state(self):
        if not shutil.which("Xvfb") and not os.environ.get("DISPLAY"):
            self.skipTest("Debian's ParaView renders through GLX: it needs a DISPLAY or Xvfb (package xvfb)")
        with tempfile.TemporaryDirectory() as d:
            png, state = Path(d) / "case.png", Path(d) / "case.pvsm"
            r = subprocess.run([str(PARAVIEW_CASE), str(RUN.out), "--screenshot", str(png), "--state", str(state),
                                "--resolution", "640x400"], capture_output=True, text=True, env=ENV, timeout=180)
            self.assertEqual(r.returncode, 0, r.stdout + r.stderr)
            self.assertGreater(png.stat().st_size, 0)
            import vtk
            from vtk.util.numpy_support import vtk_to_numpy
            reader = vtk.vtkPNGReader()
            reader.SetFileName(str(png))
            reader.Update()
            img = reader.GetOutput()
            w, h, _ = img.GetDimensions()
            self.assertEqual((w, h), (640, 400))
            rgb = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)[:, :, :3]
            background = rgb[0, 0]
            drawn = (rgb != background).any(axis=2)
            # the specimen and the wall cover a good part of the picture, in many colours (fragments)
            self.assertGreater(drawn.mean(), 0.05)
            self.assertGreater(len(np.unique(rgb[drawn].reshape(-1, 3), axis=0)), 20)
            text = state.read_text()
            self.assertIn(str(RUN.out / "particles.pvd"), text)
            self.assertIn(str(RUN.out / "bonds.pvd"), text)
            self.assertIn("fragment_id", text)


if __name__ == "__main__":
    unittest.main()
