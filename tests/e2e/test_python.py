#!/usr/bin/python3
"""The Python package (python/agglo) on a real case folder: import from the checkout root, run a
case from a dict and from TOML, read it back as numpy arrays, checked against h5py, VTK's own
reader and summary.json; and the example script that redraws a campaign figure. The compiled part
(agglo._core, pybind11): a case run in process against the same case run by the executable, a
specimen and its bonds against `agglo pack` and numpy, an agglomerate file against h5py."""
import csv
import json
import os
import resource
import signal
import subprocess
import sys
import tempfile
import threading
import tomllib
import unittest
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import agglo  # noqa: E402
from test_cli import COAL, MAKE_LATTICE, read_vtu_arrays  # noqa: E402


def ball_case(frame_interval):
    """A temporary folder with a 201-sphere FCC ball (ball.csv) and a 20 m/s impact case of it."""
    tmp = tempfile.TemporaryDirectory()
    folder = Path(tmp.name)
    subprocess.run([sys.executable, str(MAKE_LATTICE), "0.5e-3", "3.2e-3", str(folder / "ball.csv")], check=True,
                   capture_output=True)
    case = {"material": {"file": str(COAL)},
            "specimen": {"shape": "particles", "file": str(folder / "ball.csv")},
            "impact": {"velocity": 20.0, "duration": 1.2e-4},
            "output": {"series_interval": 0, "frame_interval": frame_interval}}
    return tmp, folder, case


class Package(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp, cls.dir, cls.case = ball_case(4e-5)
        cls.summary = agglo.run(cls.case, out=cls.dir / "out", threads=1)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_import_from_the_checkout_root(self):
        r = subprocess.run(["/usr/bin/python3", "-c", "import agglo; print(agglo.load_case.__name__)"], cwd=ROOT,
                           env={**os.environ, "PYTHONPATH": "python"}, capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertEqual(r.stdout.strip(), "load_case")

    def test_run_returns_the_summary(self):
        s = self.summary
        self.assertEqual(s["status"], "completed")
        self.assertEqual(s, json.loads((self.dir / "out" / "summary.json").read_text()))
        self.assertEqual(s["particles"], 201)

    def test_series_match_h5py(self):
        case = agglo.load_case(self.dir / "out")
        with h5py.File(self.dir / "out" / "series.h5", "r") as f:
            for k in f["series"]:
                np.testing.assert_array_equal(case.series[k], f["series"][k][:])
        self.assertEqual(len(case.series["time"]), self.summary["steps"] + 1)
        self.assertEqual(case.series_units["wall_force"], "N")
        self.assertEqual(case.provenance["config_hash"], self.summary["config_hash"])
        self.assertAlmostEqual(case.series["wall_force"].max(), self.summary["max_wall_force"], delta=1e-9)

    def test_frames_match_vtk(self):
        case = agglo.load_case(self.dir / "out")
        self.assertEqual(len(case.frames), 4)
        for k, (t, particles, bonds) in enumerate(case.frames):
            f = case.frame(k)
            self.assertEqual(f.time, t)
            ref = read_vtu_arrays(particles)
            np.testing.assert_array_equal(f.particles["points"], ref["Points"])
            for name in ("radius", "velocity", "fragment_id"):
                np.testing.assert_array_equal(f.particles[name], ref[name])
            ref = read_vtu_arrays(bonds)
            np.testing.assert_array_equal(f.bonds["connectivity"].ravel(), ref["connectivity"])
            np.testing.assert_array_equal(f.bonds["break_time"], ref["break_time"])
        last = case.frame(-1)
        self.assertEqual(int((last.bonds["intact"] == 0).sum()), self.summary["bonds_broken"])

    def test_fragments_table(self):
        frags = agglo.load_case(self.dir / "out").fragments
        self.assertEqual(len(frags["mass"]), self.summary["fragment_count"] + self.summary["debris_count"])
        self.assertAlmostEqual(frags["mass"].sum(), agglo.load_case(self.dir / "out").frame(-1).particles["mass"].sum(),
                               delta=1e-15)

    def test_fragment_history_of_every_frame(self):
        case = agglo.load_case(self.dir / "out")
        h = case.fragment_history
        times = sorted(set(h["time"].tolist()))
        self.assertEqual(len(times), len(case.frames))
        # the last frame's fragments are fragments.csv's
        last = h["time"] == times[-1]
        self.assertEqual(sorted(h["fragment_id"][last].tolist()), sorted(case.fragments["fragment_id"].tolist()))
        self.assertEqual(int(h["particles"][last].sum()), self.summary["particles"])
        self.assertTrue((h["parent_fragment"][h["time"] == times[0]] == -1).all())

    def test_run_from_toml_with_overrides_and_errors(self):
        path = self.dir / "case.toml"
        path.write_text(agglo.to_toml(self.case))
        s = agglo.run(path, out=self.dir / "out2", sets={"impact.velocity": 10.0})
        self.assertEqual(s["velocity"], 10.0)
        with self.assertRaises(agglo.AggloError) as e:
            agglo.run(path, out=self.dir / "out3", sets={"impact.velocity": -1.0})
        self.assertEqual(e.exception.code, 2)
        self.assertIn("impact.velocity", str(e.exception))

    def test_campaign_table_and_the_example_figure(self):
        # a campaign.csv as agglo campaign writes it (two seeds of three conditions)
        folder = self.dir / "campaign"
        folder.mkdir()
        rows = [("cube_face_v40_s1", 1, "completed", "cube", "face", 40, 0.806, 0.21),
                ("cube_face_v40_s2", 2, "completed", "cube", "face", 40, 0.806, 0.25),
                ("sphere_face_v40_s1", 1, "completed", "sphere", "face", 40, 1.0, 0.12),
                ("sphere_face_v40_s2", 2, "completed", "sphere", "face", 40, 1.0, 0.14),
                ("cube_vertex_v40_s1", 1, "failed", "cube", "vertex", 40, 0.806, "")]
        with open(folder / "campaign.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["case", "seed", "status", "shape", "mode", "velocity", "sphericity", "damage_ratio"])
            w.writerows(rows)
        t = agglo.load_campaign(folder)
        self.assertEqual(list(t["case"]), [r[0] for r in rows])
        np.testing.assert_array_equal(t["seed"], [1, 2, 1, 2, 1])
        self.assertTrue(np.isnan(t["damage_ratio"][4]))
        out = self.dir / "damage.svg"
        r = subprocess.run(["/usr/bin/python3", str(ROOT / "python" / "examples" / "damage_vs_sphericity.py"), str(folder),
                            "--velocity", "40", "--out", str(out)], capture_output=True, text=True)
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            self.skipTest("python3-matplotlib is not installed")
        self.assertEqual(r.returncode, 0, r.stderr)
        svg = out.read_text()
        self.assertIn("<svg", svg)
        for name in ("cube", "sphere"):
            self.assertIn(name, svg)  # each shape is named on the plot
        self.assertGreater(out.with_suffix(".png").stat().st_size, 1000)
        sys.path.insert(0, str(ROOT / "python" / "examples"))
        import damage_vs_sphericity as ex
        by_mode = ex.conditions(t, 40.0)
        (s1, n1, m1, sd1, k1), (s2, n2, m2, sd2, k2) = by_mode["face"]
        self.assertEqual((n1, n2), ("cube", "sphere"))
        self.assertAlmostEqual(m1, 0.23)
        self.assertAlmostEqual(sd1, np.std([0.21, 0.25], ddof=1))
        self.assertEqual(k2, 2)

    def test_ensemble_tables_of_a_campaign(self):
        # conditions.csv and comparisons.csv as agglo campaign writes them: numbers, NaN for an
        # empty cell, booleans for true/false; an unknown table is refused by name
        folder = self.dir / "tables"
        folder.mkdir()
        (folder / "conditions.csv").write_text(
            "shape,mode,velocity,angle,resolution,replicates,n,damage_ratio_n,damage_ratio_mean,damage_ratio_std\n"
            "cube,face,20,0,1,2,2,2,0.25,0.05\nsphere,face,20,0,1,1,1,1,0.125,\n")
        (folder / "comparisons.csv").write_text(
            "velocity,quantity,comparison,difference,resolved,replicates_needed\n"
            "20,damage_ratio,mode,0.5,true,\n20,t10,mode,0,false,\n")
        c = agglo.load_campaign(folder, table="conditions")
        self.assertEqual(list(c["shape"]), ["cube", "sphere"])
        np.testing.assert_array_equal(c["damage_ratio_mean"], [0.25, 0.125])
        self.assertTrue(np.isnan(c["damage_ratio_std"][1]))
        k = agglo.load_campaign(folder, table="comparisons")
        self.assertEqual(k["resolved"].dtype, bool)
        np.testing.assert_array_equal(k["resolved"], [True, False])
        with self.assertRaises(ValueError):
            agglo.load_campaign(folder, table="bogus")
        with self.assertRaises(FileNotFoundError):
            agglo.load_campaign(folder, table="resolution")

    def test_repeated_impacts_table(self):
        case = dict(self.case, impact={"velocity": 15.0, "duration": 1.2e-4, "impacts": 2})
        summary = agglo.run(case, out=self.dir / "twice", threads=1)
        c = agglo.load_case(self.dir / "twice")
        t = c.impacts
        np.testing.assert_array_equal(t["impact"], [1, 2])
        np.testing.assert_array_equal(t["bonds_broken"], [row["bonds_broken"] for row in summary["impacts"]])
        self.assertTrue((c.impact_folder(2) / "series.h5").exists())
        self.assertEqual(c.impact_folder(1), c.folder)
        self.assertIsNone(agglo.load_case(self.dir / "out").impacts)


# skipped only where the build made no module (no pybind11); a module that is there must import
CORE_BUILT = any((ROOT / "python" / "agglo").glob("_core*.so"))


@unittest.skipUnless(CORE_BUILT, "agglo._core not built (pybind11-dev missing)")
class InProcess(unittest.TestCase):
    """agglo._core: the engine in the Python process."""

    @classmethod
    def setUpClass(cls):
        from agglo import _core  # noqa: F401  (an ImportError here is a failure, not a skip)
        cls.tmp, cls.dir, cls.case = ball_case(6e-5)
        # a packed lump: 5 mm sphere of the published coal's spheres (seconds to pack)
        cls.packed = {"material": {"file": str(COAL)},
                      "specimen": {"shape": "sphere", "equivalent_diameter": 0.005, "seed": 7}}

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_a_run_in_process_is_the_executable_run(self):
        # the same case, one thread each: the engine is deterministic, so every number of the
        # summary and every sample of the series agree exactly; only the provenance differs
        by_exe = agglo.run(self.case, out=self.dir / "exe", threads=1)
        before = signal.getsignal(signal.SIGINT)
        in_proc = agglo.run(self.case, out=self.dir / "inproc", threads=1, in_process=True)
        self.assertIs(signal.getsignal(signal.SIGINT), before)  # Python's Ctrl-C handler is back
        self.assertEqual(in_proc["status"], "completed")
        for k in ("particles", "bonds_initial", "bonds_broken", "damage_ratio", "max_wall_force", "steps",
                  "fragment_count", "largest_fragment_mass_fraction", "energy_balance_error"):
            self.assertEqual(in_proc[k], by_exe[k], k)
        self.assertIn("in process", in_proc["provenance"]["command_line"])
        a, b = agglo.load_case(self.dir / "exe"), agglo.load_case(self.dir / "inproc")
        for k in ("wall_force", "kinetic_energy", "bonds_broken"):
            np.testing.assert_array_equal(a.series[k], b.series[k])
        self.assertEqual(len(b.frames), len(a.frames))
        # a second run in the same process starts clean (no stop flag or verbosity left over)
        again = agglo.run(self.case, out=self.dir / "inproc2", threads=1, in_process=True)
        self.assertEqual(again["bonds_broken"], by_exe["bonds_broken"])
        # peak_rss_bytes (issue 21): in process, the process's own peak as Python's getrusage sees
        # it (kB on Linux), never more than it afterwards; the executable's run needed less than
        # this Python process, which holds numpy, h5py and the module besides
        after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        self.assertGreater(again["peak_rss_bytes"], 10 * 2 ** 20)
        self.assertLessEqual(again["peak_rss_bytes"], after)
        self.assertGreater(by_exe["peak_rss_bytes"], 2 ** 20)
        self.assertLess(by_exe["peak_rss_bytes"], after)
        self.assertEqual(by_exe["units"]["peak_rss_bytes"], "B")

    def test_ctrl_c_stops_a_run_in_process_at_a_checkpoint(self):
        # SIGINT during a run in process (what Ctrl-C sends): the run stops at its next step with a
        # checkpoint (AggloError 130, summary "interrupted"), Python's handler comes back, and the
        # run resumed in process ends where the uninterrupted run of the executable ends
        case = dict(self.case, impact={"velocity": 20.0, "duration": 1.5e-3}, output={"series_interval": 0})
        whole = agglo.run(case, out=self.dir / "whole", threads=1)
        timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
        timer.start()
        try:
            with self.assertRaises(agglo.AggloError) as e:
                agglo.run(case, out=self.dir / "stopped", threads=1, in_process=True)
        finally:
            timer.cancel()
        self.assertEqual(e.exception.code, 128 + signal.SIGINT)
        self.assertIs(signal.getsignal(signal.SIGINT), signal.default_int_handler)
        stopped = json.loads((self.dir / "stopped" / "summary.json").read_text())
        self.assertEqual(stopped["status"], "interrupted")
        resumed = agglo.resume(self.dir / "stopped", threads=1, in_process=True)
        self.assertEqual(resumed["status"], "completed")
        for k in ("steps", "bonds_broken", "damage_ratio", "max_wall_force", "energy_balance_error"):
            self.assertEqual(resumed[k], whole[k], k)

    def test_errors_in_process_are_the_cli_errors(self):
        with self.assertRaises(agglo.AggloError) as e:
            agglo.run(self.case, out=self.dir / "bad", sets={"impact.velocity": -1.0}, in_process=True)
        self.assertEqual(e.exception.code, 2)
        self.assertIn("impact.velocity", str(e.exception))
        self.assertFalse((self.dir / "bad" / "summary.json").exists())  # refused before the folder is touched
        (self.dir / "taken").mkdir()
        (self.dir / "taken" / "summary.json").write_text("{}")
        with self.assertRaises(agglo.AggloError) as e:
            agglo.run(self.case, out=self.dir / "taken", in_process=True)
        self.assertEqual(e.exception.code, 2)
        self.assertEqual((self.dir / "taken" / "summary.json").read_text(), "{}")

    def test_specimen_and_its_bonds(self):
        sp = agglo.specimen(self.packed)
        p, b = sp.particles, sp.bonds
        # against the CLI: agglo pack of the same case prints the same counts and writes the same spheres
        path = self.dir / "packed.toml"
        path.write_text(agglo.to_toml(self.packed))
        r = subprocess.run([agglo.agglo_executable(), "pack", str(path), "--out", str(self.dir / "lump.h5")],
                           capture_output=True, text=True)
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertIn(f"left {len(p)}\n", r.stdout)
        self.assertIn(f"bonds {len(b)},", r.stdout)
        with h5py.File(self.dir / "lump.h5", "r") as f:
            np.testing.assert_array_equal(f["particles/position"][:], p.position)
            np.testing.assert_array_equal(f["particles/radius"][:], p.radius)
        # by hand: each bond joins a < b at their centre distance, strengths positive; the bonded
        # coordination and the solid fraction recomputed from the arrays are the report's
        self.assertTrue(np.all(b.a < b.b))
        d = np.linalg.norm(p.position[b.b] - p.position[b.a], axis=1)
        np.testing.assert_allclose(b.rest_length, d, rtol=1e-12)
        self.assertTrue(np.all(b.tensile_strength > 0) and np.all(b.cohesion > 0))
        self.assertAlmostEqual(b.coordination(len(p)).mean(), 2 * len(b) / len(p), places=12)
        self.assertAlmostEqual(sp.report["bonded_coordination"], 2 * len(b) / len(p), places=9)
        volume = np.pi / 6 * 0.005 ** 3
        self.assertAlmostEqual(sp.report["solid_fraction"], p.solid_volume() / volume, places=9)
        self.assertGreaterEqual(sp.report["solid_fraction"], 0.5)  # dense, as every packed specimen
        np.testing.assert_allclose(p.mass, 4 / 3 * np.pi * p.radius ** 3 * tomllib.loads(COAL.read_text())
                                   ["material"]["density"], rtol=1e-12)

    def test_read_agglomerate(self):
        path = self.dir / "packed2.toml"
        path.write_text(agglo.to_toml(self.packed))
        subprocess.run([agglo.agglo_executable(), "pack", str(path), "--out", str(self.dir / "lump2.h5")], check=True,
                       capture_output=True)
        lump = agglo.read_agglomerate(self.dir / "lump2.h5", density=1000.0)
        with h5py.File(self.dir / "lump2.h5", "r") as f:
            np.testing.assert_array_equal(lump.position, f["particles/position"][:])
            np.testing.assert_array_equal(lump.radius, f["particles/radius"][:])
            self.assertEqual(lump.description, f.attrs["description"].decode() if isinstance(
                f.attrs["description"], bytes) else f.attrs["description"])
        np.testing.assert_allclose(lump.mass, 1000.0 * 4 / 3 * np.pi * lump.radius ** 3, rtol=1e-12)
        csv_lump = agglo.read_agglomerate(self.dir / "ball.csv")
        self.assertEqual(len(csv_lump), 201)
        self.assertIsNone(csv_lump.mass)
        bad = self.dir / "bad.csv"
        bad.write_text("x,y,z,radius\n0,0,0,-1\n")
        with self.assertRaises(agglo.AggloError) as e:
            agglo.read_agglomerate(bad)
        self.assertEqual(e.exception.code, 2)
        self.assertIn("bad.csv", str(e.exception))


if __name__ == "__main__":
    unittest.main()
