#!/usr/bin/python3
"""The Python package (python/agglo) on a real case folder: import from the checkout root, run a
case from a dict and from TOML, read it back as numpy arrays, checked against h5py, VTK's own
reader and summary.json; and the example script that redraws a campaign figure."""
import csv
import json
import os
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "python"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import agglo  # noqa: E402
from test_cli import COAL, MAKE_LATTICE, read_vtu_arrays  # noqa: E402


class Package(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        cls.dir = Path(cls.tmp.name)
        subprocess.run([sys.executable, str(MAKE_LATTICE), "0.5e-3", "3.2e-3", str(cls.dir / "ball.csv")], check=True,
                       capture_output=True)
        cls.case = {"material": {"file": str(COAL)},
                    "specimen": {"shape": "particles", "file": str(cls.dir / "ball.csv")},
                    "impact": {"velocity": 20.0, "duration": 1.2e-4},
                    "output": {"series_interval": 0, "frame_interval": 4e-5}}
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


if __name__ == "__main__":
    unittest.main()
