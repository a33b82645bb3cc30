#!/usr/bin/python3
"""End-to-end tests of `agglo run`: the output contract and bad input.

Run by ctest with AGGLO set to the built binary. Numbers are checked against values computed
here independently (bond counts from an O(N^2) search, damage ratio from counts)."""
import csv
import json
import math
import re
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import tomllib
import unittest
from pathlib import Path

import h5py

ROOT = Path(__file__).resolve().parents[2]
AGGLO = os.environ.get("AGGLO", str(ROOT / "build" / "app" / "agglo"))
MAKE_LATTICE = ROOT / "scripts" / "make-lattice"
COAL = ROOT / "configs" / "materials" / "coal_published.toml"  # fixed: not moved by calibration
COAL_TENSILE = tomllib.loads(COAL.read_text())["material"]["bond"]["tensile_strength"]
# the tension cut-off (on by default): tensile failure at min(sigma-bar_c, c-bar / tan phi-bar)
_BOND = tomllib.loads(COAL.read_text())["material"]["bond"]
COAL_EFFECTIVE_TENSILE = min(_BOND["tensile_strength"],
                             _BOND["cohesion"] / math.tan(math.radians(_BOND.get("friction_angle", 28.0))))


# Rendering is off screen: no test may need a display.
ENV = {k: v for k, v in os.environ.items() if k != "DISPLAY"}


def run(args, cwd=None):
    return subprocess.run([AGGLO, *args], capture_output=True, text=True, cwd=cwd, env=ENV)


def read_png(path):
    """Width, height and RGB rows (top-down) through VTK's PNG reader, not ours."""
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
    r = vtk.vtkPNGReader()
    r.SetFileName(str(path))
    r.Update()
    img = r.GetOutput()
    w, h, _ = img.GetDimensions()
    a = vtk_to_numpy(img.GetPointData().GetScalars()).reshape(h, w, -1)[::-1, :, :3]
    return w, h, a


class CaseDir:
    """A temporary folder with a small lattice ball and a case file."""

    def __init__(self, case_text, csv_rows=None, ball=3.2e-3):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)
        self.csv = self.dir / "ball.csv"
        if csv_rows is None:
            subprocess.run([sys.executable, str(MAKE_LATTICE), "0.5e-3", str(ball), str(self.csv)],
                           check=True, capture_output=True)
        else:
            self.csv.write_text(csv_rows)
        self.case = self.dir / "case.toml"
        self.case.write_text(case_text.replace("@COAL@", str(COAL)))
        self.out = self.dir / "out"

    def run(self, *extra):
        return run(["run", str(self.case), "--out", str(self.out), *extra])

    def close(self):
        self.tmp.cleanup()


BASE_CASE = """
[material]
file = "@COAL@"

[specimen]
shape = "particles"
file = "ball.csv"

[impact]
velocity = 20.0
duration = 1.2e-4

[output]
series_interval = 0
"""


def read_csv(path):
    lines = [l for l in Path(path).read_text().splitlines() if l.strip()]
    header = lines[0].split(",")
    # an empty field is a value undefined by nature (a debris particle's hull sphericity): NaN
    return [dict(zip(header, (float(x) if x != "" else math.nan for x in l.split(",")))) for l in lines[1:]]


def read_vtu_arrays(path):
    """The named point and cell arrays of a VTU file, read by VTK's own reader (python3-vtk9)."""
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
    from vtkmodules.util.numpy_support import vtk_to_numpy
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    reader.Update()
    grid = reader.GetOutput()
    arrays = {}
    for data in (grid.GetPointData(), grid.GetCellData()):
        for k in range(data.GetNumberOfArrays()):
            arrays[data.GetArrayName(k)] = vtk_to_numpy(data.GetArray(k))
    if grid.GetPoints() is not None:
        arrays["Points"] = vtk_to_numpy(grid.GetPoints().GetData())
    if grid.GetCells() is not None and grid.GetNumberOfCells() > 0:
        arrays["connectivity"] = vtk_to_numpy(grid.GetCells().GetConnectivityArray())
    return arrays


def assert_tables_have_units(test, folder):
    """Every CSV table under `folder` has its units sidecar (issue 16): X.units.json beside X.csv
    naming the table and, in the header's order, a unit for each column (none unknown)."""
    tables = sorted(Path(folder).rglob("*.csv"))
    test.assertTrue(tables, folder)
    for table in tables:
        sidecar = table.with_suffix(".units.json")
        test.assertTrue(sidecar.exists(), sidecar)
        side = json.loads(sidecar.read_text())
        test.assertEqual(side["table"], table.name)
        header = next(l for l in table.read_text().splitlines() if not l.startswith("#")).split(",")
        test.assertEqual(list(side["units"]), header, table)
        unknown = [c for c, u in side["units"].items() if u is None]
        test.assertEqual(unknown, [], f"{table}: columns without a unit")
    return len(tables)


class OutputContract(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.case = CaseDir(BASE_CASE)
        cls.result = cls.case.run()
        cls.summary = json.loads((cls.case.out / "summary.json").read_text())

    @classmethod
    def tearDownClass(cls):
        cls.case.close()

    def test_exit_code_and_status(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        self.assertEqual(self.summary["status"], "completed")

    def test_summary_has_the_contract_fields(self):
        for key in ["particles", "bonds_initial", "bonds_broken", "bonds_broken_tensile", "bonds_broken_shear",
                    "damage_ratio", "max_wall_force", "steps", "time_step", "wall_clock_seconds", "loop_seconds",
                    "energy_balance_error"]:
            self.assertIn(key, self.summary)

    def test_counts_match_an_independent_search(self):
        rows = read_csv(self.case.csv)
        self.assertEqual(self.summary["particles"], len(rows))
        gap = 1e-4  # installation gap of coal.toml
        bonds = 0
        for i in range(len(rows)):
            for j in range(i + 1, len(rows)):
                a, b = rows[i], rows[j]
                d = math.dist((a["x"], a["y"], a["z"]), (b["x"], b["y"], b["z"]))
                if d - a["radius"] - b["radius"] < gap:
                    bonds += 1
        self.assertEqual(self.summary["bonds_initial"], bonds)
        s = self.summary
        self.assertEqual(s["bonds_broken"], s["bonds_broken_tensile"] + s["bonds_broken_shear"])
        self.assertAlmostEqual(s["damage_ratio"], s["bonds_broken"] / s["bonds_initial"], places=15)
        self.assertGreater(s["bonds_broken"], 0, "a 20 m/s impact should break bonds")

    def test_series_every_step_and_peak_not_missed(self):
        with h5py.File(self.case.out / "series.h5", "r") as f:
            t = f["/series/time"][:]
            force = f["/series/wall_force"][:]
            broken = f["/series/bonds_broken"][:]
        self.assertEqual(len(t), self.summary["steps"] + 1)
        self.assertEqual(len(force), len(t))
        dt = self.summary["time_step"]
        self.assertAlmostEqual(t[1] - t[0], dt, delta=1e-12 * dt)
        self.assertEqual(max(force), self.summary["max_wall_force"])
        self.assertEqual(broken[-1], self.summary["bonds_broken"])
        self.assertGreater(self.summary["max_wall_force"], 0.0)

    def test_resolved_config_holds_every_parameter(self):
        resolved = tomllib.loads((self.case.out / "case.resolved.toml").read_text())
        m = resolved["material"]
        for key in ["model", "effective_modulus", "stiffness_ratio", "youngs_modulus", "poisson_ratio",
                    "restitution", "friction"]:
            self.assertIn(key, m["contact"])
        for key in ["effective_modulus", "stiffness_ratio", "radius_multiplier", "tensile_strength",
                    "tensile_strength_std", "cohesion", "cohesion_std", "friction_angle", "moment_factor",
                    "installation_gap"]:
            self.assertIn(key, m["bond"])
        self.assertIn("viscous_ratio", m["damping"])
        self.assertEqual(m["bond"]["tensile_strength"], COAL_TENSILE)  # from the material file
        for key in ["mode", "velocity", "angle", "gap", "wall", "duration"]:
            self.assertIn(key, resolved["impact"])
        self.assertEqual(resolved["time"]["step"], "auto")
        for key in ["dir", "frame_interval", "series_interval", "render"]:
            self.assertIn(key, resolved["output"])

    def test_resolved_config_reruns_to_the_same_result(self):
        # the resolved config is a complete case: run it again and get the same numbers
        out2 = self.case.dir / "rerun"
        r = run(["run", str(self.case.out / "case.resolved.toml"), "--out", str(out2)])
        self.assertEqual(r.returncode, 0, r.stderr)
        s2 = json.loads((out2 / "summary.json").read_text())
        for key in ["bonds_initial", "bonds_broken", "max_wall_force", "steps", "time_step"]:
            self.assertEqual(s2[key], self.summary[key], key)


    def test_vtk_frames_read_with_vtk(self):
        import xml.etree.ElementTree as ET
        import vtk
        from vtk.util.numpy_support import vtk_to_numpy

        frames = {}
        for kind in ("particles", "bonds"):
            root = ET.parse(self.case.out / f"{kind}.pvd").getroot()
            frames[kind] = [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]
        # a frame at the start, every frame_interval (1e-4 s by default) and at the end
        times = [t for t, _ in frames["particles"]]
        self.assertEqual(times[0], 0.0)
        self.assertEqual(len(times), 3)  # 0, 1e-4, end (1.2e-4)
        self.assertAlmostEqual(times[-1], self.summary["steps"] * self.summary["time_step"], delta=1e-12)
        reader = vtk.vtkXMLUnstructuredGridReader()
        reader.SetFileName(str(self.case.out / frames["particles"][-1][1]))
        reader.Update()
        grid = reader.GetOutput()
        self.assertEqual(grid.GetNumberOfPoints(), self.summary["particles"])
        pd = grid.GetPointData()
        for name, components in [("id", 1), ("radius", 1), ("mass", 1), ("velocity", 3),
                                 ("angular_velocity", 3), ("displacement", 3)]:
            self.assertIsNotNone(pd.GetArray(name), name)
            self.assertEqual(pd.GetArray(name).GetNumberOfComponents(), components, name)
        radius = vtk_to_numpy(pd.GetArray("radius"))
        rows = read_csv(self.case.csv)
        self.assertEqual(list(radius), [r["radius"] for r in rows])  # same order as the particle file
        reader.SetFileName(str(self.case.out / frames["bonds"][-1][1]))
        reader.Update()
        bonds = reader.GetOutput()
        self.assertEqual(bonds.GetNumberOfCells(), self.summary["bonds_initial"])
        self.assertEqual(bonds.GetNumberOfPoints(), self.summary["particles"])
        cd = bonds.GetCellData()
        intact = vtk_to_numpy(cd.GetArray("intact"))
        mode = vtk_to_numpy(cd.GetArray("failure_mode"))
        break_time = vtk_to_numpy(cd.GetArray("break_time"))
        self.assertEqual(int(intact.sum()), self.summary["bonds_initial"] - self.summary["bonds_broken"])
        self.assertEqual(int((mode == 1).sum()), self.summary["bonds_broken_tensile"])
        self.assertEqual(int((mode == 2).sum()), self.summary["bonds_broken_shear"])
        self.assertTrue(((break_time < 0) == (intact == 1)).all())
        # a bond broken in tension failed with its tensile stress at the effective strength, the
        # tension cut-off min(sigma-bar_c, c-bar / tan phi-bar) of the material
        tensile = vtk_to_numpy(cd.GetArray("tensile_stress"))
        self.assertTrue((tensile[mode == 1] >= COAL_EFFECTIVE_TENSILE * (1 - 1e-9)).all())
        for name in ["normal_force", "shear_force", "shear_stress"]:
            self.assertIsNotNone(cd.GetArray(name), name)

    def test_fragment_ids_match_a_breadth_first_search_over_intact_bonds(self):
        import xml.etree.ElementTree as ET
        from collections import deque
        import vtk
        from vtk.util.numpy_support import vtk_to_numpy

        def frames(kind):
            root = ET.parse(self.case.out / f"{kind}.pvd").getroot()
            return [d.get("file") for d in root.iter("DataSet")]

        reader = vtk.vtkXMLUnstructuredGridReader()
        for pfile, bfile in zip(frames("particles"), frames("bonds")):
            reader.SetFileName(str(self.case.out / pfile))
            reader.Update()
            fid = vtk_to_numpy(reader.GetOutput().GetPointData().GetArray("fragment_id")).copy()
            reader.SetFileName(str(self.case.out / bfile))
            reader.Update()
            grid = reader.GetOutput()
            intact = vtk_to_numpy(grid.GetCellData().GetArray("intact"))
            n = len(fid)
            adjacency = [[] for _ in range(n)]
            for k in range(grid.GetNumberOfCells()):
                if intact[k]:
                    ids = grid.GetCell(k).GetPointIds()
                    a, b = ids.GetId(0), ids.GetId(1)
                    adjacency[a].append(b)
                    adjacency[b].append(a)
            component = [-1] * n
            count = 0
            for start in range(n):
                if component[start] >= 0:
                    continue
                component[start] = count
                queue = deque([start])
                while queue:
                    i = queue.popleft()
                    for j in adjacency[i]:
                        if component[j] < 0:
                            component[j] = count
                            queue.append(j)
                count += 1
            # the same partition: a one-to-one map between BFS components and fragment ids
            pairs = set(zip(component, fid))
            self.assertEqual(len(pairs), count, pfile)
            self.assertEqual(len(set(fid)), count, pfile)
        # the final frame's partition is the one of fragments.csv
        lines = (self.case.out / "fragments.csv").read_text().splitlines()
        header = lines[0].split(",")
        rows = [dict(zip(header, l.split(","))) for l in lines[1:]]
        self.assertEqual(len(rows), count)
        self.assertEqual(sorted(int(r["fragment_id"]) for r in rows), sorted(set(int(x) for x in fid)))
        self.assertEqual(sum(int(r["particles"]) for r in rows), self.summary["particles"])
        self.assertEqual(sum(1 for r in rows if int(r["particles"]) > 1), self.summary["fragment_count"])
        self.assertEqual(sum(1 for r in rows if int(r["particles"]) == 1), self.summary["debris_count"])
        # mass conserved: the fragments' masses add up to the specimen's (round-off of the sums only)
        particles = read_csv(self.case.csv)
        mass = sum(4 / 3 * math.pi * 1540 * p["radius"] ** 3 for p in particles)
        self.assertAlmostEqual(sum(float(r["mass"]) for r in rows), mass, delta=1e-12 * mass)
        largest = max(float(r["mass"]) for r in rows)
        self.assertAlmostEqual(self.summary["largest_fragment_mass_fraction"], largest / mass, delta=1e-12)

    def test_fragments_command_over_saved_frames_agrees_with_the_run(self):
        def rows(path):
            lines = Path(path).read_text().splitlines()
            header = lines[0].split(",")
            return [dict(zip(header, l.split(","))) for l in lines[1:]]

        during = rows(self.case.out / "fragments.csv")
        copy = self.case.dir / "copy"
        import shutil
        shutil.copytree(self.case.out, copy)
        r = run(["fragments", str(copy)])
        self.assertEqual(r.returncode, 0, r.stderr)
        after = rows(copy / "fragments.csv")
        self.assertEqual([(x["fragment_id"], x["particles"], x["mass"]) for x in during],
                         [(x["fragment_id"], x["particles"], x["mass"]) for x in after])
        for a, b in zip(during, after):
            self.assertAlmostEqual(float(a["hull_volume"]), float(b["hull_volume"]), delta=1e-12 * float(a["mass"]) + 1e-18)
        series = (copy / "fragments_series.csv").read_text().splitlines()
        self.assertEqual(len(series) - 1, 3)  # one row per saved frame
        self.assertEqual(series[1].split(",")[1:3], ["1", "0"])  # frame 0: one whole agglomerate

    def test_summary_names_the_case(self):
        s = self.summary
        self.assertEqual(s["shape"], "particles")
        self.assertEqual(s["velocity"], 20.0)
        self.assertGreater(s["time_of_max_wall_force"], 0.0)
        with h5py.File(self.case.out / "series.h5", "r") as f:
            ke = f["/series/kinetic_energy"][:]
            fragment_count = f["/series/fragment_count"][:]
            t = f["/series/time"][:]
            force = f["/series/wall_force"][:]
        self.assertEqual(fragment_count[0], 1)  # the whole ball
        self.assertEqual(fragment_count[-1], s["fragment_count"])
        # the ball starts with (1/2) M v^2 and no spin
        rows = read_csv(self.case.csv)
        mass = sum(4 / 3 * math.pi * 1540 * r["radius"] ** 3 for r in rows)
        self.assertAlmostEqual(ke[0], 0.5 * mass * 20.0 ** 2, delta=1e-9 * ke[0])
        self.assertAlmostEqual(t[list(force).index(max(force))], s["time_of_max_wall_force"], delta=1e-15)


    def test_energy_budget_balances(self):
        # series.h5 carries the energy budget: stored + dissipated = input, within the stated
        # tolerance (1e-3 of the input; a 20 m/s coal impact measures ~1e-5), recomputed here
        s = self.summary
        names = ["kinetic_energy", "elastic_energy_bonds", "elastic_energy_contacts", "damping_dissipated",
                 "friction_dissipated", "bond_broken_energy", "wall_work", "input_energy", "energy_error"]
        with h5py.File(self.case.out / "series.h5", "r") as f:
            g = f["/series"]
            self.assertEqual(int(g.attrs["particles"]), s["particles"])
            self.assertEqual(int(g.attrs["bonds_initial"]), s["bonds_initial"])
            d = {}
            for name in names:
                self.assertIn(name, g)
                self.assertEqual(len(g[name]), len(g["time"]), name)
                units = g[name].attrs["units"]
                self.assertEqual(units.decode() if isinstance(units, bytes) else units, "J", name)
                d[name] = g[name][:]
        n = len(d["kinetic_energy"])
        stored = [d["kinetic_energy"][i] + d["elastic_energy_bonds"][i] + d["elastic_energy_contacts"][i]
                  for i in range(n)]
        dissipated = [d["damping_dissipated"][i] + d["friction_dissipated"][i] + d["bond_broken_energy"][i]
                      for i in range(n)]
        input0 = d["input_energy"][0]
        # t = 0: the input is the initial energy, nothing dissipated yet, no wall work (fixed wall)
        self.assertAlmostEqual(input0, stored[0], delta=1e-12 * input0)
        self.assertEqual(dissipated[0], 0.0)
        for i in range(n):
            self.assertEqual(d["wall_work"][i], 0.0)
            self.assertAlmostEqual(d["input_energy"][i], input0 + d["wall_work"][i], delta=1e-12 * input0)
            err = stored[i] + dissipated[i] - d["input_energy"][i]
            self.assertAlmostEqual(d["energy_error"][i], err, delta=1e-12 * input0)
        worst = max(abs(e) for e in d["energy_error"]) / max(d["input_energy"])
        self.assertLess(worst, 1e-3)
        self.assertAlmostEqual(s["energy_balance_error"], worst, delta=1e-12)
        # the impact broke bonds, damped and slid: every term took a share
        self.assertGreater(d["damping_dissipated"][-1], 0.0)
        self.assertGreater(d["friction_dissipated"][-1], 0.0)
        self.assertGreater(d["bond_broken_energy"][-1], 0.0)
        self.assertLess(d["kinetic_energy"][-1], d["kinetic_energy"][0])


class RepeatedImpacts(unittest.TestCase):
    """[impact] impacts = 3 (issue 18): the largest fragment of each impact strikes again, with the
    bonds it ended with. Checked against the frames VTK reads back: the relaunched body is the
    largest component by mass over intact bonds of the frame before (a breadth-first search here),
    its bonds those among its particles, and the breaks add up."""

    @classmethod
    def setUpClass(cls):
        cls.case = CaseDir(BASE_CASE)
        cls.result = cls.case.run("--set", "impact.impacts=3", "--set", "impact.velocity=15")
        cls.summary = json.loads((cls.case.out / "summary.json").read_text())

    @classmethod
    def tearDownClass(cls):
        cls.case.close()

    def final_frames(self, folder):
        import xml.etree.ElementTree as ET
        files = {}
        for kind in ("particles", "bonds"):
            root = ET.parse(folder / f"{kind}.pvd").getroot()
            files[kind] = [folder / d.get("file") for d in root.iter("DataSet")]
        return files

    def bonds_of(self, path):
        import vtk
        from vtk.util.numpy_support import vtk_to_numpy
        reader = vtk.vtkXMLUnstructuredGridReader()
        reader.SetFileName(str(path))
        reader.Update()
        grid = reader.GetOutput()
        intact = vtk_to_numpy(grid.GetCellData().GetArray("intact"))
        pairs = []
        for k in range(grid.GetNumberOfCells()):
            ids = grid.GetCell(k).GetPointIds()
            pairs.append((ids.GetId(0), ids.GetId(1), int(intact[k])))
        return pairs

    def test_each_impact_relaunches_the_largest_fragment_with_its_damage(self):
        from collections import deque
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        rows = read_csv(self.case.out / "impacts.csv")
        self.assertEqual(rows, [{k: (float(v) if not isinstance(v, bool) else v) for k, v in r.items()}
                                for r in self.summary["impacts"]])
        self.assertEqual(len(rows), 3)  # at 15 m/s each impact leaves a fragment to relaunch
        self.assertEqual(rows[0]["particles"], self.summary["particles"])
        self.assertEqual(rows[0]["bonds_broken"], self.summary["bonds_broken"])
        folders = [self.case.out] + [self.case.out / "impacts" / f"impact_{k}" for k in range(2, len(rows) + 1)]
        total_mass = None
        for k in range(1, len(rows)):
            before, after = self.final_frames(folders[k - 1]), self.final_frames(folders[k])
            radius = read_vtu_arrays(before["particles"][-1])["radius"]
            mass = 4 / 3 * math.pi * 1540 * radius ** 3
            if total_mass is None:
                total_mass = mass.sum()
            bonds = self.bonds_of(before["bonds"][-1])
            n = len(radius)
            adjacency = [[] for _ in range(n)]
            for a, b, intact in bonds:
                if intact:
                    adjacency[a].append(b)
                    adjacency[b].append(a)
            seen, components = [False] * n, []
            for start in range(n):
                if seen[start]:
                    continue
                seen[start], members, queue = True, [], deque([start])
                while queue:
                    i = queue.popleft()
                    members.append(i)
                    for j in adjacency[i]:
                        if not seen[j]:
                            seen[j] = True
                            queue.append(j)
                components.append(sorted(members))
            # the heaviest component; a monodisperse ball may split into pieces of equal mass, of
            # which the engine launches the one of lowest fragment id (the labeller's, not known
            # here): among tied ones, the one whose bonds the next impact starts with
            heaviest = max(sum(mass[i] for i in c) for c in components)
            tied = [c for c in components if abs(sum(mass[i] for i in c) - heaviest) <= 1e-12 * heaviest]
            launched = len(self.bonds_of(self.final_frames(folders[k])["bonds"][0]))

            def kept_of(c):
                inside = set(c)
                return [(a, b, intact) for a, b, intact in bonds if a in inside and b in inside]
            largest = next((c for c in tied if len(kept_of(c)) == launched), tied[0])
            kept = kept_of(largest)
            row = rows[k]
            self.assertEqual(row["particles"], len(largest))
            self.assertAlmostEqual(row["launched_mass_fraction"], sum(mass[i] for i in largest) / total_mass,
                                   delta=1e-12)
            self.assertEqual(row["bonds_intact_at_launch"], sum(intact for _, _, intact in kept))
            # the next impact's frames: its particles, its bonds (broken ones kept), its breaks
            first = self.bonds_of(after["bonds"][0])
            last = self.bonds_of(after["bonds"][-1])
            self.assertEqual(len(first), len(kept))
            self.assertEqual(sum(i for _, _, i in first), row["bonds_intact_at_launch"])
            self.assertEqual(row["bonds_broken"], row["bonds_intact_at_launch"] - sum(i for _, _, i in last))
            self.assertAlmostEqual(row["damage_ratio"], row["bonds_broken"] / row["bonds_intact_at_launch"],
                                   delta=1e-15)
            # the largest fragment of the impact before is what was launched
            self.assertAlmostEqual(row["launched_mass_fraction"], rows[k - 1]["largest_fragment_of_original"],
                                   delta=1e-12)
            # at rest after settling, then launched: the kinetic energy at t = 0 is M v^2 / 2
            with h5py.File(folders[k] / "series.h5", "r") as f:
                kinetic = f["/series/kinetic_energy"][0]
            launched = sum(mass[i] for i in largest)
            self.assertAlmostEqual(kinetic / (0.5 * launched * 15.0 ** 2), 1.0, delta=1e-9)
        cumulative = 0
        for row in rows:
            cumulative += row["bonds_broken"]
            self.assertEqual(row["cumulative_bonds_broken"], cumulative)
            self.assertAlmostEqual(row["cumulative_damage_ratio"], cumulative / self.summary["bonds_initial"],
                                   delta=1e-15)
            self.assertAlmostEqual(row["breakage"], 1 - row["largest_fragment_mass_fraction"], delta=1e-15)
            self.assertGreater(row["max_wall_force"], 0.0)
        self.assertGreater(rows[-1]["cumulative_damage_ratio"], rows[0]["cumulative_damage_ratio"],
                           "the relaunched fragment breaks further")
        # the sequence's totals at the top of the summary, for a campaign's conditions
        self.assertEqual(self.summary["impacts_done"], 3)
        self.assertEqual(self.summary["cumulative_damage_ratio"], rows[-1]["cumulative_damage_ratio"])
        self.assertEqual(self.summary["final_largest_fragment_of_original"], rows[-1]["largest_fragment_of_original"])
        # every table of the case and of its later impacts has its units
        self.assertGreaterEqual(assert_tables_have_units(self, self.case.out), 7)
        units = json.loads((self.case.out / "impacts.units.json").read_text())["units"]
        self.assertEqual((units["max_wall_force"], units["breakage"], units["impact"]), ("N", "1", "1"))

    def test_a_sequence_ends_when_nothing_is_left_to_relaunch(self):
        # at 40 m/s the first impact pulverises the ball: the second leaves no fragment of two
        # particles, and the sequence says so and stops there
        r = run(["run", str(self.case.case), "--out", str(self.case.dir / "fine"), "--set", "impact.impacts=5",
                 "--set", "impact.velocity=40"])
        self.assertEqual(r.returncode, 0, r.stderr)
        rows = read_csv(self.case.dir / "fine" / "impacts.csv")
        self.assertLess(len(rows), 5)
        self.assertIn(f"the sequence ends after {len(rows)} of 5 impacts", r.stderr)
        self.assertEqual(rows[-1]["fragment_count"], 0)  # debris only: nothing of two particles to relaunch

    def test_bad_impact_count_names_the_key(self):
        r = run(["run", str(self.case.case), "--out", str(self.case.dir / "bad"), "--set", "impact.impacts=0"])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("impact.impacts", r.stderr)


class Overrides(unittest.TestCase):
    def test_sampled_series_keeps_the_peak(self):
        # with a sampling interval each wall-force sample is the largest over its interval
        case = CaseDir(BASE_CASE.replace("series_interval = 0", "series_interval = 1e-5"))
        try:
            r = case.run()
            self.assertEqual(r.returncode, 0, r.stderr)
            s = json.loads((case.out / "summary.json").read_text())
            with h5py.File(case.out / "series.h5", "r") as f:
                force = f["/series/wall_force"][:]
            self.assertLess(len(force), s["steps"] / 100)
            self.assertEqual(max(force), s["max_wall_force"])
        finally:
            case.close()

    def test_set_overrides_keys_and_case_keys_override_material_file(self):
        case = CaseDir(BASE_CASE + "\n[time]\nstep = 2e-8\n")
        try:
            r = case.run("--set", "impact.velocity=0", "--set", "material.bond.tensile_strength=1e7",
                         "--set", "impact.duration=2e-6")
            self.assertEqual(r.returncode, 0, r.stderr)
            resolved = tomllib.loads((case.out / "case.resolved.toml").read_text())
            self.assertEqual(resolved["impact"]["velocity"], 0.0)
            self.assertEqual(resolved["material"]["bond"]["tensile_strength"], 1e7)
            self.assertEqual(resolved["time"]["step"], 2e-8)
            s = json.loads((case.out / "summary.json").read_text())
            self.assertEqual(s["steps"], 100)
            self.assertEqual(s["bonds_broken"], 0)  # at rest, nothing breaks
            self.assertEqual(s["max_wall_force"], 0.0)  # and nothing reaches the wall
        finally:
            case.close()


PACKED_CASE = """
[material]
file = "@COAL@"

[specimen]
shape = "@SHAPE@"
equivalent_diameter = 7e-3
cache = "packed.h5"

[impact]
mode = "@MODE@"
velocity = 15.0
duration = 1e-4
"""


class Shapes(unittest.TestCase):
    def test_shapes_table(self):
        r = run(["shapes"])
        self.assertEqual(r.returncode, 0, r.stderr)
        rows = {l.split()[0]: l.split() for l in r.stdout.splitlines()[1:7]}
        expected = {"sphere": ("-", "-", "-", "1.000"), "tetrahedron": ("4", "6", "4", "0.671"),
                    "cube": ("6", "12", "8", "0.806"), "octahedron": ("8", "12", "6", "0.846"),
                    "dodecahedron": ("12", "30", "20", "0.910"), "icosahedron": ("20", "30", "12", "0.939")}
        for name, values in expected.items():
            self.assertEqual(tuple(rows[name][1:5]), values, name)


class PackedSpecimen(unittest.TestCase):
    def case(self, shape, mode):
        return CaseDir(PACKED_CASE.replace("@SHAPE@", shape).replace("@MODE@", mode), csv_rows="x,y,z,radius\n")

    def test_packed_case_runs_reports_and_reuses_its_cache(self):
        case = self.case("octahedron", "vertex")
        try:
            r = case.run()
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("packed", r.stderr)
            # the packing says how it goes (issue 16): its stages in order, each with steps and seconds
            stages = [l for l in r.stderr.splitlines() if l.startswith("agglo: packing: ")]
            self.assertIn("spheres placed in the container", stages[0])
            self.assertTrue(any("grown to full size" in l for l in stages), stages)
            self.assertIn("carved to the octahedron", stages[-1])
            self.assertTrue(all(re.search(r"\(\d+ steps, [\d.]+ s\)$", l) for l in stages[:-1]), stages)
            s = json.loads((case.out / "summary.json").read_text())
            sp = s["specimen"]
            self.assertEqual(s["shape"], "octahedron")
            self.assertEqual(sp["carved_particles"] - sp["floaters_removed"], s["particles"])
            self.assertGreater(sp["packing_porosity"], 0.35)
            self.assertLess(sp["packing_porosity"], 0.41)
            self.assertAlmostEqual(s["mean_coordination"], 2 * s["bonds_initial"] / s["particles"], places=12)
            # how dense it is (issue 17): the bonded coordination is the bonds' own count, the
            # solid fraction the complement of the porosity, the losses the carved less the kept
            self.assertEqual(sp["genesis"], "isotropic_stress")  # the default since 2026-12-19
            self.assertAlmostEqual(sp["bonded_coordination"], s["mean_coordination"], places=12)
            self.assertAlmostEqual(sp["solid_fraction"], 1.0 - sp["porosity"], places=12)
            self.assertEqual(sp["particles_lost"], sp["carved_particles"] - s["particles"])
            self.assertGreaterEqual(sp["solid_fraction"], 0.5)
            self.assertGreaterEqual(sp["bonded_coordination"], 5.0)
            self.assertLessEqual(sp["contact_coordination"], sp["bonded_coordination"])
            with h5py.File(case.dir / "packed.h5", "r") as f:
                self.assertEqual(f["/particles/position"].shape, (s["particles"], 3))
            # the second run reloads the cache and gives the same result bit for bit
            out2 = case.dir / "again"
            r2 = run(["run", str(case.case), "--out", str(out2)])
            self.assertEqual(r2.returncode, 0, r2.stderr)
            self.assertIn("reloaded", r2.stderr)
            self.assertNotIn("agglo: packing:", r2.stderr)  # nothing packed
            s2 = json.loads((out2 / "summary.json").read_text())
            for key in ["particles", "bonds_initial", "bonds_broken", "max_wall_force", "steps"]:
                self.assertEqual(s2[key], s[key], key)
            # a changed packing parameter does not reuse it
            r3 = run(["run", str(case.case), "--out", str(case.dir / "third"), "--set", "specimen.seed=2"])
            self.assertEqual(r3.returncode, 0, r3.stderr)
            self.assertIn("packed", r3.stderr)
        finally:
            case.close()

    def test_a_hollow_specimen_is_refused_with_its_cause(self):
        # issue 17: a 6 mm sphere with a 3 um installation gap kept 9 of 132 particles and ran;
        # the relaxed genesis refuses it, naming the genesis that makes it dense (the default now)
        case = self.case("sphere", "face")
        try:
            sets = ["--set", "specimen.equivalent_diameter=6e-3", "--set", "material.bond.installation_gap=3e-6",
                    "--set", "specimen.cache=''", "--set", "impact.duration=2e-5"]
            r = run(["run", str(case.case), "--out", str(case.out), *sets, "--set", "specimen.genesis=relaxed"])
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("is not dense", r.stderr)
            self.assertIn('specimen.genesis = "isotropic_stress"', r.stderr)
            # on P&C's genesis (the default) this small sphere keeps 105 of 133 particles (solid
            # fraction 0.49, coordination 4.7): refused too, with the cause that remains
            r = run(["run", str(case.case), "--out", str(case.dir / "dense"), *sets])
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("is not dense", r.stderr)
            self.assertIn('genesis "isotropic_stress"', r.stderr)
            self.assertIn("raise specimen.equivalent_diameter or the installation gap", r.stderr)
        finally:
            case.close()

    def test_an_oblique_settled_impact_keeps_coulomb_at_the_wall(self):
        # issue 17: the wall's tangential force (series.h5) never exceeds mu times its normal
        # force at any sample, every step sampled (1e-9 for rounding); the settled state is
        # recorded and the launch starts at the impact velocity
        case = self.case("cube", "edge")
        try:
            r = run(["run", str(case.case), "--out", str(case.out), "--set", "impact.angle=50",
                     "--set", "impact.settle=true", "--set", "impact.duration=6e-5"])
            self.assertEqual(r.returncode, 0, r.stderr)
            s = json.loads((case.out / "summary.json").read_text())
            self.assertTrue(s["settle"]["settled"])
            self.assertLess(s["settle"]["unbalanced_force_ratio"], 1e-4)
            self.assertEqual(s["settle"]["bonds_broken"], 0)
            self.assertIn("settled in", r.stderr)
            with h5py.File(case.out / "series.h5", "r") as f:
                g = f["/series"]
                fn, ft = g["wall_force"][:], g["wall_force_tangential"][:]
                self.assertEqual(g["wall_force_tangential"].attrs["units"].decode() if isinstance(
                    g["wall_force_tangential"].attrs["units"], bytes) else g["wall_force_tangential"].attrs["units"], "N")
            self.assertGreater(ft.max(), 0.0)
            for a, b in zip(ft, fn):
                self.assertLessEqual(a, 0.3 * b * (1 + 1e-9) + 1e-15)
        finally:
            case.close()

    def test_sphere_has_no_edge_mode(self):
        case = self.case("sphere", "edge")
        try:
            r = case.run()
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("a sphere has one impact mode", r.stderr)
        finally:
            case.close()

    def test_pack_command_writes_a_reloadable_file(self):
        case = self.case("cube", "face")
        try:
            out = case.dir / "cube.csv"
            r = run(["pack", str(case.case), "--out", str(out)])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("mean bonded coordination", r.stdout)
            rows = read_csv(out)
            left = int(next(l for l in r.stdout.splitlines() if l.startswith("carved")).split()[-1])
            self.assertEqual(len(rows), left)
        finally:
            case.close()


CAMPAIGN = """
[campaign]
base = "case.toml"
out = "campaign"
shapes = ["sphere", "cube"]
modes = ["face", "vertex"]
velocities = [12.0]
seeds = [1]

[set]
"specimen.equivalent_diameter" = 6e-3
"impact.duration" = 6e-5
"""

# the sphere alone, in its one mode: the breakage-parameter campaigns
SPHERE_CAMPAIGN = CAMPAIGN.replace('shapes = ["sphere", "cube"]', 'shapes = ["sphere"]').replace(
    'modes = ["face", "vertex"]', 'modes = ["face"]')


class DistributedCampaign(unittest.TestCase):
    """A campaign spread over processes (issue 21), against one serial run of it: 2 shapes x their
    modes x seeds 1 and 2 (6 impacts, 4 packings)."""

    @classmethod
    def setUpClass(cls):
        cls.case = CaseDir(PACKED_CASE.replace("@SHAPE@", "sphere").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n")
        cls.campaign = cls.case.dir / "campaign.toml"
        cls.campaign.write_text(CAMPAIGN.replace("seeds = [1]", "seeds = [1, 2]"))
        serial = run(["campaign", str(cls.campaign), "--out", str(cls.case.dir / "serial")])
        assert serial.returncode == 0, serial.stderr

    @classmethod
    def tearDownClass(cls):
        cls.case.close()

    def assert_serial_report(self, folder):
        """campaign.csv equal to the serial run's but for the timing columns, the ensemble tables equal."""
        rows = lambda f: [{k: v for k, v in row.items() if "seconds" not in k}
                          for row in csv.DictReader((f / "campaign.csv").read_text().splitlines())]
        self.assertEqual(rows(self.case.dir / "serial"), rows(folder))
        for table in ("conditions.csv", "comparisons.csv"):
            self.assertEqual((self.case.dir / "serial" / table).read_text(), (folder / table).read_text(), table)

    def test_shards_split_the_cases_and_merge_into_the_serial_report(self):
        # --shard I/N (issue 21, a scheduler's job array): two shards run side by side in one folder,
        # each a disjoint set of whole packing groups; the campaign run afterwards without --shard
        # finds every case completed and writes the report a serial run writes (campaign.csv equal
        # but for the timing columns)
        import fcntl
        case, campaign = self.case, self.campaign
        one = {**ENV, "OMP_NUM_THREADS": "1"}
        shards = [subprocess.Popen([AGGLO, "campaign", str(campaign), "--out", str(case.dir / "sharded"), "--shard",
                                    f"{i}/2"], env=one, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                  for i in (1, 2)]
        for p in shards:
            _, err = p.communicate(timeout=600)
            self.assertEqual(p.returncode, 0, err)
            self.assertIn("without --shard", err)
        self.assertFalse((case.dir / "sharded" / "campaign.csv").exists())  # no report from a part
        parts = [json.loads((case.dir / "sharded" / "shards" / f"shard_{i}_of_2" / "shard.json").read_text())
                 for i in (1, 2)]
        names = [set(p["cases"]) for p in parts]
        self.assertFalse(names[0] & names[1])
        every = {row["case"] for row in csv.DictReader((case.dir / "serial" / "campaign.csv").read_text().splitlines())}
        self.assertEqual(names[0] | names[1], every)
        self.assertEqual(len(every), 6)
        for part in names:  # a packing's cases in one shard: no two shards pack one cache file
            packs = {n.split("_")[0] + "_" + n.split("_")[-1] for n in part}
            for other in names:
                if other is not part:
                    self.assertFalse(packs & {n.split("_")[0] + "_" + n.split("_")[-1] for n in other})
        # the merge: nothing runs again, and the table is the serial one's
        merged = run(["campaign", str(campaign), "--out", str(case.dir / "sharded")])
        self.assertEqual(merged.returncode, 0, merged.stderr)
        self.assertIn("6 cases already completed", merged.stderr)
        self.assert_serial_report(case.dir / "sharded")
        # the locks: shards share the folder, a whole campaign excludes them and they it
        lock = open(case.dir / "sharded" / ".agglo.lock", "a")
        try:
            fcntl.flock(lock, fcntl.LOCK_SH)  # as a running shard holds it
            r = run(["campaign", str(campaign), "--out", str(case.dir / "sharded")])
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("in use", r.stderr)
            r = run(["campaign", str(campaign), "--out", str(case.dir / "sharded"), "--shard", "1/2"])
            self.assertEqual(r.returncode, 0, r.stderr)
            fcntl.flock(lock, fcntl.LOCK_UN)
            fcntl.flock(lock, fcntl.LOCK_EX)  # as a whole campaign holds it
            r = run(["campaign", str(campaign), "--out", str(case.dir / "sharded"), "--shard", "2/2"])
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("in use", r.stderr)
        finally:
            lock.close()
        for bad in ("3/2", "0/2", "1/0", "x", "1/2/3", "-1/2"):
            r = run(["campaign", str(campaign), "--out", str(case.dir / "sharded"), "--shard", bad])
            self.assertEqual(r.returncode, 2, bad)
            self.assertIn("--shard", r.stderr, bad)

    @unittest.skipUnless(shutil.which("mpirun") and "MPI campaigns" in run(["--version"]).stdout,
                         "agglo built without MPI, or no mpirun")
    def test_mpi_ranks_share_the_cases_and_write_the_serial_report(self):
        # mpirun -n 2 agglo campaign (issue 21): rank 0 hands the packings, then the impacts, out
        # to whichever rank is free; the report is the serial run's (campaign.csv equal but for the
        # timing columns); every case ran once, and a second MPI run, or a serial one, finds them
        # all completed
        case, campaign = self.case, self.campaign
        mpi_env = {**ENV, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
        mpirun = ["mpirun", "-n", "2", "--oversubscribe", AGGLO]
        r = subprocess.run([*mpirun, "campaign", str(campaign), "--out", str(case.dir / "mpi")], capture_output=True,
                           text=True, env=mpi_env, timeout=600)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn("2 MPI ranks", r.stderr)
        ranks = {line.rsplit(" on rank ", 1)[1] for line in r.stderr.splitlines()
                 if line.startswith("campaign: started ") and " on rank " in line}
        self.assertEqual(ranks, {"0", "1"})  # both ranks ran cases
        self.assertEqual(r.stderr.count(" done on rank "), 4 + 6)  # 4 packings, 6 impacts, each once
        self.assert_serial_report(case.dir / "mpi")
        again = subprocess.run([*mpirun, "campaign", str(campaign), "--out", str(case.dir / "mpi")],
                               capture_output=True, text=True, env=mpi_env, timeout=600)
        self.assertEqual(again.returncode, 0, again.stderr)
        self.assertIn("6 cases already completed", again.stderr)
        self.assertEqual(again.stderr.count("campaign: started "), 0)
        alone = run(["campaign", str(campaign), "--out", str(case.dir / "mpi")])
        self.assertIn("6 cases already completed", alone.stderr)
        # under mpirun only the campaign shares work out: a run is refused, on every rank
        bad = subprocess.run([*mpirun, "run", str(case.case), "--out", str(case.dir / "one")], capture_output=True,
                             text=True, env=mpi_env, timeout=120)
        self.assertEqual(bad.returncode, 2, bad.stderr)
        self.assertIn("only agglo campaign", bad.stderr)


class Campaign(unittest.TestCase):
    def test_campaign_runs_each_case_once_and_tabulates_them(self):
        case = CaseDir(PACKED_CASE.replace("@SHAPE@", "sphere").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n")
        try:
            campaign = case.dir / "campaign.toml"
            campaign.write_text(CAMPAIGN)
            r = run(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 0, r.stderr)
            lines = (case.dir / "campaign" / "campaign.csv").read_text().splitlines()
            header = lines[0].split(",")
            rows = [dict(zip(header, l.split(","))) for l in lines[1:]]
            # the sphere has one mode: 1 + 2 cases
            self.assertEqual(sorted(r["case"] for r in rows), ["cube_face_v12_s1", "cube_vertex_v12_s1", "sphere_face_v12_s1"])
            for row in rows:
                self.assertEqual(row["status"], "completed")
                s = json.loads((case.dir / "campaign" / "cases" / row["case"] / "summary.json").read_text())
                self.assertEqual(float(row["max_wall_force"]), s["max_wall_force"])
                self.assertEqual(row["mode"], s["mode"])
            # each shape packed once, into the campaign's cache
            self.assertEqual(sorted(p.name for p in (case.dir / "campaign" / "cache").iterdir()), ["cube_s1.h5", "sphere_s1.h5"])
            # the study's figures, and the size-distribution table checked against fragments.csv
            figures = case.dir / "campaign" / "figures"
            for name in ("max_wall_force_vs_sphericity_v12", "damage_ratio_vs_sphericity_v12", "wall_force_vs_time_cube",
                         "damage_ratio_vs_time_sphere", "fragment_sizes_v12", "montage_v12"):
                self.assertTrue((figures / (name + ".png")).exists(), name)
            # each chart has its SVG twin, well-formed XML with a line per mode (the montage is an image)
            import xml.etree.ElementTree as ET
            for name in ("max_wall_force_vs_sphericity_v12", "damage_ratio_vs_time_sphere", "fragment_sizes_v12"):
                root = ET.parse(figures / (name + ".svg")).getroot()
                self.assertTrue(root.tag.endswith("svg"), name)
            root = ET.parse(figures / "damage_ratio_vs_sphericity_v12.svg").getroot()
            names = [g.get("data-name") for g in root.iter("{http://www.w3.org/2000/svg}g") if g.get("class") == "line"]
            self.assertEqual(names, ["face", "vertex"])
            self.assertFalse((figures / "montage_v12.svg").exists())
            w, h, _ = read_png(figures / "montage_v12.png")
            self.assertEqual(w, 2 * 480 + 3 * 4)  # modes face and vertex across
            table = (case.dir / "campaign" / "fragment_sizes.csv").read_text().splitlines()
            head = table[0].split(",")
            sizes = {row.split(",")[0]: dict(zip(head, row.split(","))) for row in table[1:]}
            self.assertEqual(sorted(sizes), sorted(r["case"] for r in rows))
            for name, row in sizes.items():
                frags = read_csv(case.dir / "campaign" / "cases" / name / "fragments.csv")
                total = sum(f["mass"] for f in frags)
                d0 = json.loads((case.dir / "campaign" / "cases" / name / "summary.json").read_text())["original_diameter"]
                passing = sum(f["mass"] for f in frags if f["equivalent_diameter"] < 0.5 * d0) / total
                self.assertAlmostEqual(float(row["passing_0.5D"]), passing, places=12)
                self.assertEqual(int(row["fragments"]), sum(1 for f in frags if f["particles"] >= 2))
            # resumable: a second run runs nothing again
            stamp = (case.dir / "campaign" / "cases" / "cube_face_v12_s1" / "summary.json").stat().st_mtime_ns
            r2 = run(["campaign", str(campaign)])
            self.assertEqual(r2.returncode, 0, r2.stderr)
            self.assertIn("3 cases already completed", r2.stderr)
            self.assertEqual((case.dir / "campaign" / "cases" / "cube_face_v12_s1" / "summary.json").stat().st_mtime_ns, stamp)
            # provenance beside the table, not in its rows
            side = json.loads((case.dir / "campaign" / "campaign.json").read_text())
            self.assertEqual(side["cases"], 3)
            self.assertIn("campaign", side["provenance"]["command_line"])
            # a changed [set] makes every completed case stale: each runs again, and says so
            campaign.write_text(CAMPAIGN.replace('"impact.duration" = 6e-5', '"impact.duration" = 5e-5'))
            r3 = run(["campaign", str(campaign)])
            self.assertEqual(r3.returncode, 0, r3.stderr)
            self.assertEqual(r3.stderr.count("was completed with another config"), 3, r3.stderr)
            s = json.loads((case.dir / "campaign" / "cases" / "cube_face_v12_s1" / "summary.json").read_text())
            self.assertAlmostEqual(s["simulated_time"], 5e-5, delta=s["time_step"])
        finally:
            case.close()

    def test_replicates_make_each_condition_an_ensemble(self):
        # replicates = 2: seeds 1 and 2 of one condition; conditions.csv holds their statistics,
        # recomputed here from campaign.csv (Python's statistics module; t_0.975 with 1 dof from
        # the tables)
        case = CaseDir(PACKED_CASE.replace("@SHAPE@", "sphere").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n")
        try:
            campaign = case.dir / "campaign.toml"
            campaign.write_text(CAMPAIGN.replace("seeds = [1]", "replicates = 2"))
            r = run(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 0, r.stderr)
            every = list(csv.DictReader((case.dir / "campaign" / "campaign.csv").read_text().splitlines()))
            self.assertEqual(len(every), 6)
            runs = [row for row in every if row["shape"] == "sphere"]
            self.assertEqual(sorted(row["case"] for row in runs), ["sphere_face_v12_s1", "sphere_face_v12_s2"])
            conditions = list(csv.DictReader((case.dir / "campaign" / "conditions.csv").read_text().splitlines()))
            self.assertEqual([(c["shape"], c["mode"]) for c in conditions], [("sphere", "face"), ("cube", "face"), ("cube", "vertex")])
            c = conditions[0]
            self.assertEqual((c["shape"], c["mode"], float(c["velocity"]), c["replicates"], c["n"]), ("sphere", "face", 12.0, "2", "2"))
            for q in ("max_wall_force", "damage_ratio", "fragment_count", "largest_fragment_mass_fraction", "t10"):
                values = [float(row[q]) for row in runs]
                mean, std = statistics.mean(values), statistics.stdev(values)
                sem = std / math.sqrt(2)
                self.assertEqual(c[q + "_n"], "2")
                self.assertAlmostEqual(float(c[q + "_mean"]), mean, delta=1e-12 * abs(mean) + 1e-300)
                self.assertAlmostEqual(float(c[q + "_std"]), std, delta=1e-9 * abs(std) + 1e-300)
                self.assertAlmostEqual(float(c[q + "_sem"]), sem, delta=1e-9 * abs(sem) + 1e-300)
                self.assertAlmostEqual(float(c[q + "_ci95_low"]), mean - 12.706204736174698 * sem, delta=1e-8 * abs(mean) + 1e-300)
                self.assertAlmostEqual(float(c[q + "_ci95_high"]), mean + 12.706204736174698 * sem, delta=1e-8 * abs(mean) + 1e-300)
            # comparisons: the cube's modes paired seed by seed, each cube mode against the sphere (Welch)
            comparisons = list(csv.DictReader((case.dir / "campaign" / "comparisons.csv").read_text().splitlines()))
            value = {(row["shape"], row["mode"], row["seed"]): float(row["damage_ratio"]) for row in every}
            paired = [row for row in comparisons if row["quantity"] == "damage_ratio" and row["comparison"] == "mode"]
            self.assertEqual(len(paired), 1)
            p = paired[0]
            self.assertEqual((p["shape_a"], p["mode_a"], p["mode_b"], p["paired"]), ("cube", "face", "vertex", "true"))
            d = [value[("cube", "face", s)] - value[("cube", "vertex", s)] for s in ("1", "2")]
            mean, half = statistics.mean(d), 12.706204736174698 * statistics.stdev(d) / math.sqrt(2)
            self.assertAlmostEqual(float(p["difference"]), mean, delta=1e-12)
            self.assertAlmostEqual(float(p["ci95_low"]), mean - half, delta=1e-9)
            self.assertAlmostEqual(float(p["ci95_high"]), mean + half, delta=1e-9)
            self.assertEqual(p["resolved"], "true" if mean - half > 0 or mean + half < 0 else "false")
            welch = [row for row in comparisons if row["quantity"] == "damage_ratio" and row["comparison"] == "shape"]
            self.assertEqual(sorted(row["mode_a"] for row in welch), ["face", "vertex"])
            for w in welch:
                a = [value[("cube", w["mode_a"], s)] for s in ("1", "2")]
                b = [value[("sphere", "face", s)] for s in ("1", "2")]
                self.assertAlmostEqual(float(w["difference"]), statistics.mean(a) - statistics.mean(b), delta=1e-12)
                qa, qb = statistics.variance(a) / 2, statistics.variance(b) / 2
                if qa + qb > 0:
                    self.assertAlmostEqual(float(w["dof"]), (qa + qb) ** 2 / (qa * qa + qb * qb), places=9)
            # correlations.csv needs three shapes (here two: a header only); study.md says the same in words
            self.assertEqual((case.dir / "campaign" / "correlations.csv").read_text().splitlines(),
                             ["velocity,angle,resolution,quantity,mode,shapes,n,spearman_rho,ci95_low,ci95_high,resolved"])
            study = (case.dir / "campaign" / "study.md").read_text()
            self.assertIn("3 conditions (shape, mode, velocity), 2 replicates each (seeds 1 2), 6 of 6 runs completed", study)
            resolved = sum(row["resolved"] == "true" for row in comparisons)
            self.assertIn(f"At 12 m/s the ensemble resolves {resolved} of {len(comparisons)} differences", study)
            self.assertEqual(study.count("| resolved |"), resolved)
            # seeds and replicates together are refused, by name
            campaign.write_text(CAMPAIGN.replace("seeds = [1]", "seeds = [1]\nreplicates = 3"))
            r = run(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("campaign.replicates", r.stderr)
        finally:
            case.close()

    def test_angles_resolutions_and_spin_are_axes_of_the_study(self):
        # issue 18: oblique impacts and the particle size as axes (their own conditions, figures and
        # packings), each replicate spun about the wall normal by its seed's angle (SplitMix64,
        # recomputed here), and the resolution check recomputed from campaign.csv
        case = CaseDir(PACKED_CASE.replace("@SHAPE@", "cube").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n")
        try:
            campaign = case.dir / "campaign.toml"
            campaign.write_text(CAMPAIGN.replace('shapes = ["sphere", "cube"]', 'shapes = ["cube"]').replace(
                "seeds = [1]", "replicates = 2\nangles = [0, 30]\nresolutions = [1, 1.25]\nspin = true"))
            r = run(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 0, r.stderr)
            out = case.dir / "campaign"
            every = list(csv.DictReader((out / "campaign.csv").read_text().splitlines()))
            names = sorted(row["case"] for row in every)
            expected = sorted(f"cube_{m}_v12{a}{res}_s{s}" for m in ("face", "vertex") for a in ("", "_a30")
                              for res in ("", "_r1.25") for s in (1, 2))
            self.assertEqual(names, expected)
            self.assertTrue(all(row["status"] == "completed" for row in every))
            # one packing per (shape, resolution, seed)
            self.assertEqual(sorted(p.name for p in (out / "cache").iterdir()),
                             ["cube_r1.25_s1.h5", "cube_r1.25_s2.h5", "cube_s1.h5", "cube_s2.h5"])

            def resolved(name):
                return tomllib.loads((out / "cases" / name / "case.resolved.toml").read_text())

            def splitmix_degrees(seed):
                mask = (1 << 64) - 1
                z = (seed + 0x9e3779b97f4a7c15 + 0x7370696e) & mask
                z = ((z ^ (z >> 30)) * 0xbf58476d1ce4e5b9) & mask
                z = ((z ^ (z >> 27)) * 0x94d049bb133111eb) & mask
                z ^= z >> 31
                return 360.0 * (z >> 11) * 2.0 ** -53

            for name in names:
                c = resolved(name)
                seed = c["specimen"]["seed"]
                # the spin: the seed's own angle about z, the same for every mode, angle and resolution
                self.assertEqual(c["impact"]["rotation_angle"], splitmix_degrees(seed), name)
                self.assertEqual(c["impact"]["rotation_axis"], [0.0, 0.0, 1.0])
                self.assertEqual(c["impact"]["angle"], 30.0 if "_a30" in name else 0.0)
                factor = 1.25 if "_r1.25" in name else 1.0
                self.assertAlmostEqual(c["specimen"]["radius_min"], 0.4e-3 / factor, delta=1e-18)
                self.assertAlmostEqual(c["specimen"]["radius_max"], 0.6e-3 / factor, delta=1e-18)
                self.assertAlmostEqual(c["material"]["bond"]["installation_gap"], 1e-4 / factor, delta=1e-18)
            self.assertNotEqual(splitmix_degrees(1), splitmix_degrees(2))
            row = {r["case"]: r for r in every}
            # finer spheres fill the same volume: about 1.25^3 as many
            ratio = float(row["cube_face_v12_r1.25_s1"]["particles"]) / float(row["cube_face_v12_s1"]["particles"])
            self.assertGreater(ratio, 1.5)
            self.assertLess(ratio, 2.5)
            # the oblique cases push along the wall; the summary records the angle
            self.assertGreater(float(row["cube_face_v12_a30_s1"]["max_wall_force_tangential"]), 0.0)
            self.assertEqual(float(row["cube_face_v12_a30_s1"]["angle"]), 30.0)
            conditions = list(csv.DictReader((out / "conditions.csv").read_text().splitlines()))
            self.assertEqual(len(conditions), 8)
            self.assertIn("max_wall_force_tangential_mean", conditions[0])  # an oblique campaign reports it
            self.assertTrue((out / "figures" / "montage_v12_a30_r1.25.png").exists())
            self.assertTrue((out / "figures" / "damage_ratio_vs_sphericity_v12_a30.png").exists())
            # the resolution check: each mode contrast's change between radii / 1 and / 1.25, by hand
            checks = list(csv.DictReader((out / "resolution.csv").read_text().splitlines()))
            value = {(r["mode"], r["angle"], r["resolution"], r["seed"]): float(r["damage_ratio"]) for r in every}
            contrasts = [c for c in checks if c["kind"] == "mode_contrast"]
            self.assertEqual(len(contrasts), 2 * 6)  # two angles, six quantities (tangential: oblique)
            for c in checks:
                if c["quantity"] != "damage_ratio":
                    continue
                angle = "30" if c["angle"] == "30" else "0"
                def per_seed(res):
                    if c["kind"] == "condition":
                        return [value[(c["mode_a"], angle, res, s)] for s in ("1", "2")]
                    return [value[(c["mode_a"], angle, res, s)] - value[(c["mode_b"], angle, res, s)] for s in ("1", "2")]
                coarse, fine = per_seed("1"), per_seed("1.25")
                change = statistics.mean(fine) - statistics.mean(coarse)
                self.assertAlmostEqual(float(c["change"]), change, delta=1e-12)
                self.assertAlmostEqual(float(c["value_coarse"]), statistics.mean(coarse), delta=1e-12)
                low, high = float(c["ci95_low"]), float(c["ci95_high"])
                self.assertAlmostEqual((low + high) / 2, change, delta=1e-12)
                # Welch's half-width: t (1.96 ... 12.7 for 1 dof and up) times the combined sem
                se = math.sqrt(statistics.variance(coarse) / 2 + statistics.variance(fine) / 2)
                if se > 0:
                    self.assertGreaterEqual((high - low) / 2 / se, 1.959)
                    self.assertLessEqual((high - low) / 2 / se, 12.7063)
                self.assertEqual(c["converged"], "true" if low <= 0 <= high else "false")
            study = (out / "study.md").read_text()
            within = sum(c["converged"] == "true" for c in contrasts)
            moved = sum(c["converged"] == "false" for c in contrasts)
            self.assertIn(f"Between radii / 1 and radii / 1.25: {within} of {len(contrasts)} mode contrasts stayed within "
                          f"their intervals, {moved} moved", study)
            self.assertIn("## 12 m/s at 30°, radii / 1.25", study)
            # units: every table of the campaign and its cases; a comparison's difference has its row's unit
            assert_tables_have_units(self, out)
            self.assertEqual(json.loads((out / "resolution.units.json").read_text())["units"]["change"], "row")
            self.assertEqual({c["unit"] for c in checks if c["quantity"] == "max_wall_force"}, {"N"})
            self.assertEqual(json.loads((out / "conditions.units.json").read_text())["units"]["max_wall_force_ci95_low"], "N")
            # a spin over a base case that turns the specimen itself is refused, by name
            (case.dir / "case.toml").write_text(case.case.read_text().replace('mode = "face"', 'mode = "face"\nrotation_angle = 10'))
            r = run(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("spin", r.stderr)
        finally:
            case.close()

    def test_repeated_impacts_in_a_campaign_report_their_totals(self):
        # [set] impact.impacts = 2: each condition's ensemble of the cumulative damage after the
        # second impact, recomputed from the cases' summaries
        case = CaseDir(PACKED_CASE.replace("@SHAPE@", "cube").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n")
        try:
            campaign = case.dir / "campaign.toml"
            campaign.write_text(CAMPAIGN.replace('shapes = ["sphere", "cube"]', 'shapes = ["cube"]').replace(
                "seeds = [1]", "replicates = 2").replace('"impact.duration" = 6e-5', '"impact.duration" = 6e-5\n"impact.impacts" = 2'))
            r = run(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 0, r.stderr)
            out = case.dir / "campaign"
            conditions = {c["mode"]: c for c in csv.DictReader((out / "conditions.csv").read_text().splitlines())}
            self.assertNotIn("max_wall_force_tangential_mean", conditions["face"])  # normal incidence: not reported
            for mode in ("face", "vertex"):
                totals = [json.loads((out / "cases" / f"cube_{mode}_v12_s{s}" / "summary.json").read_text())
                          for s in (1, 2)]
                self.assertEqual([t["impacts_done"] for t in totals], [2, 2])
                for q in ("cumulative_damage_ratio", "final_largest_fragment_of_original"):
                    self.assertAlmostEqual(float(conditions[mode][q + "_mean"]), statistics.mean(t[q] for t in totals),
                                           delta=1e-12)
            every = list(csv.DictReader((out / "campaign.csv").read_text().splitlines()))
            self.assertEqual({row["impacts_done"] for row in every}, {"2"})
        finally:
            case.close()

    def assert_vp_maximum(self, j, xw, broken):
        # no (f, x W_min) on a grid has a higher binomial log-likelihood than the fit's
        import numpy as np

        def log_likelihood(f, theta):
            a = np.maximum(0.0, xw - theta)
            with np.errstate(divide="ignore"):
                return np.where(broken, np.log(-np.expm1(-f * a)), -f * a).sum()
        best = log_likelihood(j["vp_f_mat"], j["vp_x_w_min"])
        for f in np.geomspace(j["vp_f_mat"] / 100, j["vp_f_mat"] * 100, 61):
            for theta in np.linspace(0, xw[broken].min() * (1 - 1e-9), 61):
                self.assertLessEqual(log_likelihood(f, theta), best + 1e-6 * abs(best) + 1e-9)

    def test_a_campaign_over_velocities_fits_the_jk_breakage_parameters(self):
        # issue 19: t10 = A (1 - exp(-b Ecs)) over the runs (t10 in %, Ecs = v^2/2 in kWh/t), checked
        # against a brute-force profile on a grid of b here: the best fit, and the residual sum of
        # squares at each reported bound of b at S_min (1 + t^2 / (n - 2))
        import numpy as np
        case = CaseDir(PACKED_CASE.replace("@SHAPE@", "sphere").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n")
        try:
            campaign = case.dir / "campaign.toml"
            campaign.write_text(SPHERE_CAMPAIGN.replace("velocities = [12.0]", "velocities = [10.0, 15.0, 20.0, 40.0]").replace(
                '"specimen.equivalent_diameter" = 6e-3', '"specimen.equivalent_diameter" = 12e-3').replace(
                '"impact.duration" = 6e-5', '"impact.duration" = 1e-4'))
            r = run(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 0, r.stderr)
            out = case.dir / "campaign"
            j = json.loads((out / "breakage_parameters.json").read_text())
            every = list(csv.DictReader((out / "campaign.csv").read_text().splitlines()))
            e = np.array([float(row["velocity"]) ** 2 / 2 / 3600 for row in every])
            t = np.array([100 * float(row["t10"]) for row in every])
            self.assertEqual(j["points"], 4)
            self.assertEqual(sorted(p["t10"] for p in j["fitted_points"]), sorted(t.tolist()))
            self.assertTrue(t.max() > 0)
            b = np.exp(np.linspace(np.log(1e-3 / e.max()), np.log(1e3 / e.min()), 200001))
            g = -np.expm1(-np.outer(b, e))  # 1 - exp(-b E), per b and point
            a = (g @ t) / (g * g).sum(axis=1)
            rss = ((t - a[:, None] * g) ** 2).sum(axis=1)
            k = rss.argmin()
            self.assertAlmostEqual(j["jk_b"] / b[k], 1.0, delta=2e-3)
            self.assertAlmostEqual(j["jk_A"] / a[k], 1.0, delta=2e-3)
            self.assertAlmostEqual(j["jk_Ab"], j["jk_A"] * j["jk_b"], delta=1e-9 * j["jk_Ab"])
            level = rss[k] * (1 + 4.302652729749464 ** 2 / 2)  # t_0.975 with n - 2 = 2 dof
            for bound in ("jk_b_low", "jk_b_high"):
                if j[bound] is not None:
                    gb = -np.expm1(-j[bound] * e)
                    s = ((t - (gb @ t) / (gb @ gb) * gb) ** 2).sum()
                    self.assertAlmostEqual(s / level, 1.0, delta=1e-6, msg=bound)
            # t10 of 12 mm lumps of 0.8-1.2 mm spheres: a tenth is below twice the smallest sphere
            self.assertFalse(j["t10_resolved"])
            self.assertIn("not resolved", j["warning"])
            self.assertEqual([(g["shape"], g["points"]) for g in j["by_condition"]], [("sphere", 4)])
            self.assertEqual(j["units"]["jk_b"], "t/kWh")
            self.assertIn("## Breakage parameters", (out / "study.md").read_text())
            # Vogel & Peukert: one trial per run (one impact each), broken below 80 % of the mass;
            # no (f, x W_min) on a grid here has a higher binomial log-likelihood than the fit's
            broken = np.array([float(row["largest_fragment_mass_fraction"]) < 0.8 for row in every])
            self.assertEqual((j["vp_trials"], j["vp_broken"]), (4, int(broken.sum())))
            x = json.loads((out / "cases" / every[0]["case"] / "summary.json").read_text())["original_diameter"]
            xw = x * np.array([float(row["velocity"]) ** 2 / 2 for row in every])
            self.assertEqual(j["vp_f_mat"] is not None, 0 < broken.sum() < 4)  # a fit needs both outcomes
            if j["vp_f_mat"] is not None:
                self.assert_vp_maximum(j, xw, broken)
            self.assertTrue((out / "figures" / "jk_t10_vs_energy.png").exists())
            self.assertTrue((out / "figures" / "vp_breakage_probability.png").exists())
        finally:
            case.close()

    def test_a_campaign_over_sizes_fits_vogel_peukert_over_them(self):
        # issue 19: the sizes axis sets each case's equivalent diameter (the same spheres, more of
        # them); the Vogel & Peukert fit takes each trial's own size x (the packing's equal-volume
        # diameter), checked against a brute-force likelihood on a grid here
        import numpy as np
        case = CaseDir(PACKED_CASE.replace("@SHAPE@", "sphere").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n")
        try:
            campaign = case.dir / "campaign.toml"
            campaign.write_text(SPHERE_CAMPAIGN.replace("velocities = [12.0]", "velocities = [6.0, 12.0, 20.0]").replace(
                "seeds = [1]", "seeds = [1, 2]\nsizes = [5e-3, 8e-3]").replace('"specimen.equivalent_diameter" = 6e-3\n', ""))
            r = run(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 0, r.stderr)
            out = case.dir / "campaign"
            every = list(csv.DictReader((out / "campaign.csv").read_text().splitlines()))
            self.assertEqual(sorted(row["case"] for row in every),
                             sorted(f"sphere_face_v{v}_d{d}mm_s{s}" for v in (6, 12, 20) for d in (5, 8) for s in (1, 2)))
            # one packing per size and seed, shared by the velocities
            self.assertEqual(sorted(p.name for p in (out / "cache").glob("*.h5")),
                             sorted(f"sphere_d{d}mm_s{s}.h5" for d in (5, 8) for s in (1, 2)))
            size, particles = {}, {}
            for row in every:
                self.assertEqual(row["status"], "completed")
                s = json.loads((out / "cases" / row["case"] / "summary.json").read_text())
                size[row["case"]] = s["original_diameter"]
                particles.setdefault(float(row["size"]), []).append(int(row["particles"]))
                # the packing's equal-volume size near the nominal one (its porosity and the sphere
                # sizes' scatter)
                self.assertAlmostEqual(s["original_diameter"] / float(row["size"]), 1.0, delta=0.12, msg=row["case"])
            # (8 / 5)^3 = 4.1 times the spheres
            self.assertGreater(min(particles[0.008]), 3 * max(particles[0.005]))
            conditions = list(csv.DictReader(
                l for l in (out / "conditions.csv").read_text().splitlines() if not l.startswith("#")))
            self.assertEqual(sorted((c["velocity"], c["size"], c["replicates"]) for c in conditions),
                             sorted((v, d, "2") for v in ("6", "12", "20") for d in ("0.005", "0.008")))
            j = json.loads((out / "breakage_parameters.json").read_text())
            trials = j["vp_fitted_trials"]
            self.assertEqual(j["vp_trials"], 12)
            self.assertEqual(len(trials), 12)
            for t in trials:
                name = f"sphere_face_v{t['velocity']:g}_d{round(t['size'] * 1e3):d}mm_s{t['seed']}"
                self.assertEqual(t["size"], size[name])
                self.assertEqual(t["w"], t["velocity"] ** 2 / 2)
                self.assertEqual(t["broken"], t["largest_fragment_of_original"] < 0.8)
            self.assertEqual(sorted(g.get("size") for g in j["by_condition"]), [0.005, 0.008])
            self.assertEqual(j["units"]["size"], "m")
            xw = np.array([t["size"] * t["w"] for t in trials])
            broken = np.array([t["broken"] for t in trials])
            self.assertEqual(j["vp_broken"], int(broken.sum()))
            # none of the 6 m/s lumps breaks, every 20 m/s one does: a fit with both outcomes
            self.assertTrue(0 < broken.sum() < 12)
            self.assertIsNotNone(j["vp_f_mat"])
            self.assert_vp_maximum(j, xw, broken)
            self.assertIn("5 mm lumps", (out / "study.md").read_text())
            self.assertTrue((out / "figures" / "vp_breakage_probability.png").exists())
        finally:
            case.close()

    def test_bad_campaign_names_the_key(self):
        case = CaseDir(PACKED_CASE.replace("@SHAPE@", "sphere").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n")
        try:
            campaign = case.dir / "campaign.toml"
            for text, said in [(CAMPAIGN.replace('"cube"]', '"cylinder"]'), ["campaign.shapes", "cylinder"]),
                               (CAMPAIGN.replace("seeds = [1]", "resolutions = [1, 1]"),
                                ["campaign.resolutions", "1 is given twice"]),
                               (CAMPAIGN.replace("seeds = [1]", "angles = [90]"), ["campaign.angles", "[0, 90)"]),
                               (CAMPAIGN.replace("seeds = [1]", "sizes = [0.01, -0.01]"), ["campaign.sizes", "(0, 1]"]),
                               (CAMPAIGN.replace("seeds = [1]", "sizes = [0.01]"),
                                ["sizes sets each case's specimen.equivalent_diameter", "remove it from [set]"])]:
                campaign.write_text(text)
                r = run(["campaign", str(campaign)])
                self.assertEqual(r.returncode, 2, r.stderr)
                for words in said:
                    self.assertIn(words, r.stderr)
        finally:
            case.close()


class Images(unittest.TestCase):
    """In-situ images, `agglo render` over saved frames, and the case's charts."""

    @classmethod
    def setUpClass(cls):
        cls.case = CaseDir(BASE_CASE)
        cls.result = cls.case.run("--set", "output.render=true", "--set", "output.frame_interval=2e-5",
                                  "--set", "output.image_width=320", "--set", "output.image_height=180")
        cls.frames = sorted((cls.case.out / "frames").glob("particles_*.vtu"))

    @classmethod
    def tearDownClass(cls):
        cls.case.close()

    def test_one_image_per_saved_frame(self):
        self.assertEqual(self.result.returncode, 0, self.result.stderr)
        images = sorted((self.case.out / "images").glob("frame_*.png"))
        # 1.2e-4 s at 2e-5 s a frame: frames 0..6 (and the end, which falls on the last)
        self.assertGreaterEqual(len(self.frames), 7)
        self.assertEqual([p.stem[6:] for p in images], [p.stem[10:] for p in self.frames])
        summary = json.loads((self.case.out / "summary.json").read_text())
        self.assertEqual(summary["images"], len(images))
        w, h, first = read_png(images[0])
        self.assertEqual((w, h), (320, 180))
        _, _, last = read_png(images[-1])
        # the specimen breaks (20 m/s): the last image differs from the first
        self.assertGreater((first != last).any(axis=2).sum(), 200)

    def test_render_command_with_fewer_images_and_another_colouring(self):
        images = self.case.dir / "speed_images"
        r = run(["render", str(self.case.out), "--images", str(images), "--set", "output.colouring=speed",
                 "--set", "output.image_interval=5e-5"])
        self.assertEqual(r.returncode, 0, r.stderr)
        got = sorted(p.stem for p in images.glob("frame_*.png"))
        # frames about 2e-5 s apart: an image at 0, at the first frame at or past each multiple
        # of 5e-5 s, and at the last frame
        import re
        times = [float(t) for t in re.findall(r'timestep="([^"]+)"', (self.case.out / "particles.pvd").read_text())]
        self.assertEqual(len(times), len(self.frames))
        expected, next_t = [0], 5e-5
        for i, t in enumerate(times[1:], start=1):
            if t >= next_t - 1e-12 or i == len(times) - 1:
                expected.append(i)
                while next_t <= t + 1e-12:
                    next_t += 5e-5
        self.assertEqual(got, ["frame_%06d" % i for i in expected])

    @unittest.skipUnless(shutil.which("ffmpeg"), "ffmpeg is optional (Debian package ffmpeg)")
    def test_movie_with_ffmpeg(self):
        images = self.case.dir / "movie_images"
        r = run(["render", str(self.case.out), "--images", str(images), "--movie"])
        self.assertEqual(r.returncode, 0, r.stderr)
        probe = subprocess.run(["ffprobe", "-v", "error", "-count_frames", "-show_entries", "stream=width,height,nb_read_frames",
                                "-of", "csv=p=0", str(images / "movie.mp4")], capture_output=True, text=True)
        self.assertEqual(probe.returncode, 0, probe.stderr)
        w, h, n = probe.stdout.strip().split(",")
        self.assertEqual((int(w), int(h), int(n)), (320, 180, len(self.frames)))

    def test_bad_colouring_names_the_key(self):
        r = run(["render", str(self.case.out), "--set", "output.colouring=rainbow"])
        self.assertEqual(r.returncode, 2, r.stderr)
        self.assertIn("output.colouring", r.stderr)
        self.assertIn("rainbow", r.stderr)

    def test_case_charts(self):
        for name in ("fragment_sizes", "wall_force", "damage_ratio"):
            w, h, rgb = read_png(self.case.out / "figures" / (name + ".png"))
            self.assertEqual((w, h), (960, 600))
            # a white chart with a coloured line on it
            self.assertGreater((rgb == 255).all(axis=2).mean(), 0.5, name)
            self.assertGreater((abs(rgb.astype(int) - [230, 159, 0]).sum(axis=2) < 60).sum(), 30, name)


LAB_CASE = """
[material]
file = "@COAL@"

[material.bond]
tensile_strength = 30e6
cohesion = 15e6

[specimen]
shape = "@SHAPE@"
diameter = 0.005
radius_min = 0.4e-3
radius_max = 0.6e-3
cache = "lab.h5"

[test]
kind = "@KIND@"

[time]
safety = 0.4

[output]
frame_interval = 1.0
"""


class LabTests(unittest.TestCase):
    """`agglo run` of a uniaxial and a Brazilian test, and `agglo calibrate`, on small specimens."""

    def case(self, shape, kind):
        return CaseDir(LAB_CASE.replace("@SHAPE@", shape).replace("@KIND@", kind), csv_rows="x,y,z,radius\n")

    def test_uniaxial_writes_the_curve_and_the_properties(self):
        case = self.case("cylinder", "uniaxial")
        try:
            r = case.run()
            self.assertEqual(r.returncode, 0, r.stderr)
            s = json.loads((case.out / "summary.json").read_text())
            self.assertEqual(s["status"], "completed")
            self.assertEqual(s["test"], "uniaxial")
            self.assertEqual(s["height"], 0.01)  # default 2 x diameter
            # the run's peak memory (getrusage), bytes: more than the agglo binary's own, less than the machine
            self.assertIsInstance(s["peak_rss_bytes"], int)
            self.assertTrue(2 ** 20 < s["peak_rss_bytes"] < os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
            rows = read_csv(case.out / "stress_strain.csv")
            # UCS is the largest stress of the record, the stress the mean platen force over pi D^2/4
            self.assertEqual(s["ucs"], max(row["stress"] for row in rows))
            area = math.pi * 0.005 ** 2 / 4
            for row in rows[1:]:
                self.assertAlmostEqual(row["stress"], 0.5 * (row["force_bottom"] + row["force_top"]) / area,
                                       delta=1e-9 * abs(row["stress"]) + 1e-9)
            # strain = strain_rate x time
            self.assertAlmostEqual(rows[-1]["strain"], 20.0 * rows[-1]["time"], delta=1e-12)
            # E recomputed here: least squares over the pre-peak rows within 30-70 % of the peak
            peak = max(range(len(rows)), key=lambda i: rows[i]["stress"])
            window = [row for row in rows[:peak + 1] if 0.3 * s["ucs"] <= row["stress"] <= 0.7 * s["ucs"]]
            mx = sum(w["strain"] for w in window) / len(window)
            my = sum(w["stress"] for w in window) / len(window)
            ml = sum(w["lateral_strain"] for w in window) / len(window)
            sxx = sum((w["strain"] - mx) ** 2 for w in window)
            e = sum((w["strain"] - mx) * (w["stress"] - my) for w in window) / sxx
            nu = sum((w["strain"] - mx) * (w["lateral_strain"] - ml) for w in window) / sxx
            self.assertAlmostEqual(s["youngs_modulus"] / e, 1.0, places=9)
            self.assertAlmostEqual(s["poisson_ratio"], nu, places=9)
            self.assertEqual(s["modulus_fit_points"], len(window))
            self.assertEqual(s["stop_reason"], "post_peak")
            self.assertLess(rows[-1]["stress"], 0.7 * s["ucs"])
            self.assertEqual(rows[-1]["cracks_tensile"] + rows[-1]["cracks_shear"], s["bonds_broken"])
            with h5py.File(case.out / "series.h5", "r") as f:
                self.assertEqual(len(f["/series/stress"]), len(rows))
            resolved = tomllib.loads((case.out / "case.resolved.toml").read_text())
            self.assertEqual(resolved["test"]["kind"], "uniaxial")
            self.assertEqual(resolved["specimen"]["diameter"], 0.005)
        finally:
            case.close()

    def test_brazilian_reports_two_f_over_pi_d_t(self):
        case = self.case("disc", "brazilian")
        try:
            # the 5 x 2.5 mm disc of ~48 spheres checks the formulas, not the material: at the edge
            # of dense (bonded coordination 5.0 on P&C's genesis, 4.8 on the relaxed one), so the
            # density check is loosened for it
            r = case.run("--set", "specimen.min_solid_fraction=0.45", "--set", "specimen.min_coordination=4.5")
            self.assertEqual(r.returncode, 0, r.stderr)
            s = json.loads((case.out / "summary.json").read_text())
            self.assertEqual(s["thickness"], 0.0025)  # default diameter / 2
            self.assertAlmostEqual(s["tensile_strength"] / (2 * s["peak_force"] / (math.pi * 0.005 * 0.0025)), 1.0,
                                   places=12)
            # where it failed, recounted from the frames: the bonds broken by the peak's time
            # (bonds frame: break_time) whose midpoint at the start (first bonds frame) lay in the
            # outer 15 % of the platen separation
            frames = sorted((case.out / "frames").glob("bonds_*.vtu"))
            first, last = read_vtu_arrays(frames[0]), read_vtu_arrays(frames[-1])
            rows = read_csv(case.out / "stress_strain.csv")
            peak_time = max(rows, key=lambda row: row["stress"])["time"]
            ends = first["connectivity"].reshape(-1, 2)
            z = 0.5 * (first["Points"][ends[:, 0], 2] + first["Points"][ends[:, 1], 2])
            broke = last["break_time"]
            by_peak = (broke >= 0) & (broke <= peak_time)
            middle = z.min() + 0.5 * (z.max() - z.min())  # bond midpoints span the disc almost symmetrically
            self.assertEqual(s["peak_cracks"], int(by_peak.sum()))
            self.assertGreater(s["peak_cracks"], 0)
            near = (abs(z - middle) > 0.35 * s["initial_platen_separation"]) & by_peak
            # the platens' middle is not the bond midpoints' middle: allow one bond either way
            self.assertAlmostEqual(s["peak_cracks_near_platens"], near.sum() / by_peak.sum(), delta=1.5 / by_peak.sum())
        finally:
            case.close()

    def test_direct_tension_pulls_the_grips_apart(self):
        case = self.case("cylinder", "tension")
        try:
            r = case.run()
            self.assertEqual(r.returncode, 0, r.stderr)
            s = json.loads((case.out / "summary.json").read_text())
            self.assertEqual(s["test"], "tension")
            self.assertGreater(s["grip_particles"], 0)
            rows = read_csv(case.out / "stress_strain.csv")
            # sigma_t is the largest tensile stress, the mean grip force over pi D^2 / 4
            self.assertEqual(s["tensile_strength"], max(row["stress"] for row in rows))
            area = math.pi * 0.005 ** 2 / 4
            for row in rows[1:]:
                self.assertAlmostEqual(row["stress"], 0.5 * (row["force_bottom"] + row["force_top"]) / area,
                                       delta=1e-9 * abs(row["stress"]) + 1e-9)
            self.assertGreater(s["tensile_strength"], 0)
            self.assertEqual(s["stop_reason"], "post_peak")
            resolved = tomllib.loads((case.out / "case.resolved.toml").read_text())
            self.assertEqual(resolved["test"]["grip_fraction"], 0.1)
        finally:
            case.close()

    @staticmethod
    def write_calibration(case, more_targets="", own=False):
        """A one-seed, one-iteration calibration of the case beside its direct tension twin."""
        (case.dir / "tension.toml").write_text(case.case.read_text().replace('kind = "uniaxial"', 'kind = "tension"'))
        (case.dir / "calib.toml").write_text(
            '[calibration]\nuniaxial = "case.toml"\ntension = "tension.toml"\nseeds = [1]\niterations = 1\n'
            f'out = "cal"\ncheck_own_packings = {"true" if own else "false"}\n'
            '[calibration.targets]\nyoungs_modulus = 2.0e9\npoisson_ratio = 0.2\nucs = 30e6\n' + more_targets)

    def test_calibrate_writes_a_runnable_material(self):
        case = self.case("cylinder", "uniaxial")
        try:
            self.write_calibration(case)
            r = run(["calibrate", str(case.dir / "calib.toml")])
            self.assertEqual(r.returncode, 0, r.stderr)
            j = json.loads((case.dir / "cal" / "calibration.json").read_text())
            self.assertEqual(j["evaluations"], 2)
            self.assertNotIn("on_own_packings", j)  # check_own_packings = false (write_calibration)
            for key in ["youngs_modulus", "poisson_ratio", "ucs"]:
                self.assertIn("measured", j["targets"][key])
                self.assertIn("achieved", j["targets"][key])
            m = tomllib.loads((case.dir / "cal" / "material.toml").read_text())["material"]
            self.assertEqual(m["bond"]["effective_modulus"], j["micro_parameters"]["bond.effective_modulus"])
            self.assertTrue((case.dir / "cal" / "final" / "uniaxial_s1.csv").exists())
            # the direct tensile strength of the fitted material, reported, not fitted: the peak of
            # its own record
            direct = j["targets"]["direct_tensile_strength"]
            self.assertFalse(direct["fitted"])
            rows = read_csv(case.dir / "cal" / "final" / "tension_s1.csv")
            self.assertEqual(direct["per_seed"][0], max(row["stress"] for row in rows))
            self.assertAlmostEqual(direct["ucs_ratio"], j["targets"]["ucs"]["achieved"] / direct["achieved"], places=12)
            # the fitted material runs as a [material] file
            r2 = case.run("--set", f"material.file={case.dir / 'cal' / 'material.toml'}", "--set", "test.max_strain=1e-3")
            self.assertEqual(r2.returncode, 0, r2.stderr)
            assert_tables_have_units(self, case.dir / "cal")
            assert_tables_have_units(self, case.out)  # the lab test's stress_strain.csv
            units = json.loads((case.out / "stress_strain.units.json").read_text())["units"]
            self.assertEqual((units["stress"], units["strain"], units["time"]), ("Pa", "1", "s"))
        finally:
            case.close()

    def test_calibrate_fits_the_bond_friction_angle_to_a_direct_tensile_target(self):
        case = self.case("cylinder", "uniaxial")
        try:
            self.write_calibration(case, 'direct_tensile_strength = 3e6\n[calibration.bounds]\nfriction_angle_max = 70\n',
                                   own=True)
            r = run(["calibrate", str(case.dir / "calib.toml")])
            self.assertEqual(r.returncode, 0, r.stderr)
            j = json.loads((case.dir / "cal" / "calibration.json").read_text())
            direct = j["targets"]["direct_tensile_strength"]
            self.assertTrue(direct["fitted"])
            self.assertEqual(direct["measured"], 3e6)
            # the result rerun on specimens packed with it: every fitted target, one value per seed
            own = j["on_own_packings"]
            for key in ["youngs_modulus", "poisson_ratio", "ucs", "direct_tensile_strength"]:
                self.assertEqual(own[key]["measured"], j["targets"][key]["measured"])
                self.assertEqual(len(own[key]["per_seed"]), 1)
                self.assertEqual(own[key]["achieved"], own[key]["per_seed"][0])
            self.assertGreater(own["ucs"]["achieved"], 0)
            self.assertTrue((case.dir / "cal" / "cache").is_dir())
            self.assertIn("on packings of the fitted material itself", r.stderr)
            # the achieved value is the fitted evaluation's, the peak of its own record
            rows = read_csv(case.dir / "cal" / "final" / "tension_s1.csv")
            self.assertEqual(direct["per_seed"][0], max(row["stress"] for row in rows))
            best = j["history"][j["best_evaluation"]]
            self.assertEqual(best["mean"]["direct_tensile_strength"], direct["achieved"])
            # the step moved the friction angle from the material's 28 degrees, within its bounds
            phi = j["micro_parameters"]["bond.friction_angle"]
            self.assertEqual(j["history"][0]["bond_friction_angle"], 28.0)
            self.assertNotEqual(j["history"][1]["bond_friction_angle"], 28.0)
            self.assertLessEqual(j["history"][1]["bond_friction_angle"], 70.0)
            self.assertEqual(best["bond_friction_angle"], phi)
            m = tomllib.loads((case.dir / "cal" / "material.toml").read_text())["material"]
            self.assertEqual(m["bond"]["friction_angle"], phi)
            header = (case.dir / "cal" / "iterations.csv").read_text().splitlines()[0].split(",")
            self.assertIn("bond_friction_angle", header)
            self.assertIn("direct_tensile_strength", header)
            # without a tension case the target is refused, naming the key
            (case.dir / "bad.toml").write_text(
                (case.dir / "calib.toml").read_text().replace('tension = "tension.toml"\n', ''))
            r = run(["calibrate", str(case.dir / "bad.toml")])
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("calibration.targets.direct_tensile_strength", r.stderr)
        finally:
            case.close()

    def test_bad_lab_keys_name_file_line_and_key(self):
        case = self.case("cylinder", "triaxial")
        try:
            r = case.run()
            self.assertEqual(r.returncode, 2, r.stderr)
            line = case.case.read_text().splitlines().index('kind = "triaxial"') + 1
            self.assertIn(f"case.toml:{line}:", r.stderr)
            self.assertIn("test.kind", r.stderr)
        finally:
            case.close()
        case = CaseDir(LAB_CASE.replace("@SHAPE@", "cylinder").replace("@KIND@", "uniaxial").replace("diameter = 0.005\n", ""),
                       csv_rows="x,y,z,radius\n")
        try:
            r = case.run()
            self.assertEqual(r.returncode, 2, r.stderr)
            line = case.case.read_text().splitlines().index('shape = "cylinder"') + 1
            self.assertIn(f"case.toml:{line}:", r.stderr)
            self.assertIn("specimen.diameter", r.stderr)
        finally:
            case.close()


class Validate(unittest.TestCase):
    """agglo validate: the report, the JSON, the figures, resuming, and a bad measurement file."""

    def test_bad_measurement_file_names_line_and_column(self):
        with tempfile.TemporaryDirectory() as d:
            data = Path(d) / "data.csv"
            data.write_text("test,ucs\nuniaxial,abc\n")
            r = run(["validate", str(data), "--out", str(Path(d) / "out")])
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("data.csv:2:10: column 'ucs': 'abc' is not a number", r.stderr)

    def test_small_validation_writes_report_json_figures_and_resumes(self):
        with tempfile.TemporaryDirectory() as d:
            data = Path(d) / "data.csv"
            data.write_text("test,size,strain_rate,ucs\nuniaxial,0.004,300,30e6\nuniaxial,0.004,900,34e6\n")
            out = Path(d) / "out"
            args = ["validate", str(data), "--out", str(out), "--seeds", "1", "--extensions", "rate",
                    "--bases", str(ROOT / "configs" / "validation")]
            r = run(args)
            self.assertEqual(r.returncode, 0, r.stderr)
            v = json.loads((out / "validation.json").read_text())
            self.assertEqual(len(v["points"]), 2)
            self.assertEqual(v["simulations"], 2 + 2 * 3)  # base + the rate scan's 3 nodes
            self.assertEqual(v["failed_simulations"], 0)
            self.assertIn("conclusion", v)
            self.assertTrue((out / "report.md").read_text().startswith("# Validation against"))
            for f in ("figures/measured_vs_simulated_ucs.png", "figures/residuals.png", "figures/scan_rate.png"):
                self.assertTrue((out / f).exists(), f)
            r = run(args)  # resumed: nothing run again, the same numbers
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("2 of 2 runs already completed", r.stderr)  # the base model
            self.assertIn("6 of 6 runs already completed", r.stderr)  # the rate scan
            self.assertEqual(json.loads((out / "validation.json").read_text())["points"], v["points"])


    def test_impact_measurements_run_impact_cases_with_their_conditions(self):
        # impact rows map shape, mode, velocity and size onto the impact base case; the report's
        # simulated means are the child runs' own summaries
        with tempfile.TemporaryDirectory() as d:
            data = Path(d) / "impact.csv"
            data.write_text("test,shape,mode,velocity,size,damage_ratio,max_wall_force,broken\n"
                            "impact,cube,face,10,0.006,0.02,150,0\nimpact,cube,vertex,20,0.006,0.05,200,0\n")
            out = Path(d) / "out"
            r = run(["validate", str(data), "--out", str(out), "--seeds", "1", "--extensions", "rate",
                     "--bases", str(ROOT / "configs" / "validation")])
            self.assertEqual(r.returncode, 0, r.stderr)
            v = json.loads((out / "validation.json").read_text())
            self.assertEqual(v["failed_simulations"], 0)
            self.assertEqual(len(v["points"]), 6)  # two conditions x three quantities
            for cond, mode, velocity in [("impact_cube_face_d0.006_v10", "face", 10),
                                         ("impact_cube_vertex_d0.006_v20", "vertex", 20)]:
                s = json.loads((out / "runs" / f"{cond}_base_s1" / "summary.json").read_text())
                self.assertEqual((s["shape"], s["mode"], s["velocity"]), ("cube", mode, velocity))
                points = {p["quantity"]: p for p in v["points"] if p["condition"] == cond}
                for q in ("damage_ratio", "max_wall_force"):  # the one seed's value (a log-mean of one: to round-off)
                    self.assertAlmostEqual(points[q]["simulated"], s[q], delta=1e-12 * abs(s[q]) + 1e-15)
                self.assertAlmostEqual(points["damage_ratio"]["residual"], points["damage_ratio"]["measured"] - s["damage_ratio"],
                                       places=12)


class BadInput(unittest.TestCase):
    def expect_error(self, case_text, fragments, csv_rows=None, code=2, extra=()):
        case = CaseDir(case_text, csv_rows=csv_rows)
        try:
            r = case.run(*extra)
            self.assertEqual(r.returncode, code, r.stderr)
            for frag in fragments:
                self.assertIn(frag, r.stderr)
            return case.out
        finally:
            case.close()

    def test_unknown_key_names_file_line_and_key(self):
        text = BASE_CASE.replace("velocity = 20.0", "velocity = 20.0\nvelocty = 3.0")
        line = text.splitlines().index("velocty = 3.0") + 1
        self.expect_error(text, [f"case.toml:{line}:", "impact.velocty", "not a known key"])

    def test_wrong_type_names_the_key(self):
        text = BASE_CASE.replace("velocity = 20.0", 'velocity = "fast"')
        self.expect_error(text, ["impact.velocity", "must be a number"])

    def test_negative_modulus_is_rejected_with_its_value(self):
        text = BASE_CASE + "\n[material.bond]\neffective_modulus = -1e9\n"
        self.expect_error(text, ["material.bond.effective_modulus", "-1000000000", "out of range"])

    def test_zero_density(self):
        text = BASE_CASE.replace('file = "@COAL@"', 'file = "@COAL@"\ndensity = 0')
        self.expect_error(text, ["material.density", "out of range"])

    def test_nan_in_config(self):
        text = BASE_CASE.replace("velocity = 20.0", "velocity = nan")
        self.expect_error(text, ["impact.velocity", "nan"])

    def test_negative_radius_in_csv(self):
        self.expect_error(BASE_CASE, ["ball.csv:3", "radius", "-0.001"],
                          csv_rows="x,y,z,radius\n0,0,0,0.001\n0.01,0,0,-0.001\n")

    def test_nan_in_csv(self):
        self.expect_error(BASE_CASE, ["ball.csv:2", "column 2 (y)", "nan"], csv_rows="x,y,z,radius\n0,nan,0,0.001\n")

    def test_missing_column_in_csv(self):
        self.expect_error(BASE_CASE, ["ball.csv:1", "radius"], csv_rows="x,y,z\n0,0,0\n")

    def test_overlapping_particles_in_csv(self):
        self.expect_error(BASE_CASE, ["particles 1 and 2", "overlap"],
                          csv_rows="x,y,z,radius\n0,0,0,0.001\n0.0015,0,0,0.001\n")

    def test_step_beyond_stability_is_refused(self):
        self.expect_error(BASE_CASE + "\n[time]\nstep = 1e-5\n", ["time step", "stability limit"])

    def test_step_above_recommended_is_warned_about(self):
        case = CaseDir(BASE_CASE + "\n[time]\nstep = 1.5e-7\n")
        try:
            r = case.run("--set", "impact.duration=3e-6")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("warning: time step", r.stderr)
        finally:
            case.close()

    def test_missing_shape(self):
        self.expect_error(BASE_CASE.replace('shape = "particles"\n', ""), ["shape is required"])

    def test_blow_up_leaves_valid_outputs(self):
        # the run stops as blown up once a particle exceeds runaway_speed; what was written stays valid
        case = CaseDir(BASE_CASE + "\n[time]\nrunaway_speed = 5.0\n")
        try:
            r = case.run()
            self.assertEqual(r.returncode, 3, r.stderr)
            self.assertIn("blew up", r.stderr)
            s = json.loads((case.out / "summary.json").read_text())
            self.assertEqual(s["status"], "failed")
            self.assertIn("blew up", s["error"])
            with h5py.File(case.out / "series.h5", "r") as f:
                self.assertGreaterEqual(len(f["/series/time"]), 1)
                self.assertEqual(len(f["/series/time"]), len(f["/series/wall_force"]))
            tomllib.loads((case.out / "case.resolved.toml").read_text())
        finally:
            case.close()


if __name__ == "__main__":
    unittest.main()
