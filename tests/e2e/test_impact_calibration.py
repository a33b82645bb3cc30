#!/usr/bin/python3
"""End-to-end test of the calibration's second step (`[[calibration.targets.impact]]`): a hidden
micro-parameter that only impact sees is recovered within the uncertainty the fit states.

The "measured" data are made by the engine with the hidden material on packings the calibration
never sees (seeds 101 and up, against its 1 and up): the lab targets (E, nu, UCS of four 5 mm
cylinders) and the impact target (the damage ratio of eight 6 mm lumps at 15 m/s), each with its
standard error. The hidden parameter is the bond dashpots' ratio (0.5; the start is 0): it damps
the lump's breakage (at 15 m/s the damage ratio falls from about 0.73 at 0 to 0.62 at 0.1 and 0.50
at 0.5; at 8 m/s it saturates beyond 0.1, too flat to find 0.5) and leaves the quasi-static
laboratory tests alone, so the lab step cannot find it and the impact step must. The fit's stated
95 % interval (the profile) must hold the hidden value and exclude the start, and the compression
targets must still be met by the returned material."""
import csv
import json
import statistics
import subprocess
import sys
import tempfile
import tomllib
import unittest
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_cli import AGGLO, COAL, ENV, LAB_CASE  # noqa: E402

HIDDEN = 0.5
HIDDEN_SETS = [f"material.bond.viscous_ratio_{k}={HIDDEN}" for k in ("normal", "shear", "rotational")]

UNIAXIAL = (LAB_CASE.replace("@SHAPE@", "cylinder").replace("@KIND@", "uniaxial")
            .replace("tensile_strength = 30e6", "tensile_strength = 7.9e6").replace("cohesion = 15e6", "cohesion = 3.95e6"))

IMPACT = """
[material]
file = "@COAL@"

[specimen]
shape = "sphere"
equivalent_diameter = 6e-3
cache = "impact.h5"

[impact]
velocity = 15.0
duration = 3e-4

[output]
render = false
frame_interval = 1e-3
"""


def agglo(args, cwd, timeout=1200):
    return subprocess.run([AGGLO, *args], capture_output=True, text=True, cwd=cwd, timeout=timeout,
                          env={**ENV, "OMP_NUM_THREADS": "1"})


def sets(values):
    out = []
    for v in values:
        out += ["--set", v]
    return out


class ImpactCalibration(unittest.TestCase):
    def test_a_hidden_impact_parameter_is_recovered_within_the_stated_uncertainty(self):
        with tempfile.TemporaryDirectory() as tmp:
            d = Path(tmp)
            (d / "uniaxial.toml").write_text(UNIAXIAL.replace("@COAL@", str(COAL)))
            (d / "impact.toml").write_text(IMPACT.replace("@COAL@", str(COAL)))

            # the measurements: the hidden material on packings the calibration never sees
            def measure(case, seed):
                out = d / "measured" / f"{case}_{seed}"
                r = agglo(["run", f"{case}.toml", "--out", str(out), "-q", "--set", f"specimen.seed={seed}",
                           "--set", f'specimen.cache="measured_{case}_{seed}.h5"', *sets(HIDDEN_SETS)], d)
                self.assertEqual(r.returncode, 0, r.stderr)
                return json.loads((out / "summary.json").read_text())

            jobs = [("uniaxial", s) for s in range(101, 105)] + [("impact", s) for s in range(101, 109)]
            with ThreadPoolExecutor(2) as pool:
                results = list(pool.map(lambda j: measure(*j), jobs))
            lab, lumps = results[:4], results[4:]

            def mean_se(xs):
                return statistics.mean(xs), statistics.stdev(xs) / len(xs) ** 0.5

            ucs, ucs_se = mean_se([x["ucs"] for x in lab])
            damage, damage_se = mean_se([x["damage_ratio"] for x in lumps])
            (d / "cal.toml").write_text(f"""
[calibration]
uniaxial = "uniaxial.toml"
seeds = [1, 2, 3, 4]
iterations = 6
out = "cal"
check_own_packings = false  # the impact step is under test (the lab fit's own-packing rerun is in test_cli.py)

[calibration.targets]
youngs_modulus = {statistics.mean(x["youngs_modulus"] for x in lab)}
poisson_ratio = {statistics.mean(x["poisson_ratio"] for x in lab)}
ucs = {ucs}

[calibration.tolerance]
youngs_modulus = 0.03
poisson_ratio = 0.02
ucs = 0.03

[calibration.uncertainty]
ucs = {ucs_se}

[[calibration.targets.impact]]
quantity = "damage_ratio"
value = {damage}
uncertainty = {damage_se}

[calibration.impact]
case = "impact.toml"
seeds = [1, 2, 3, 4, 5, 6, 7, 8]
unknowns = ["bond_viscous_ratio"]
iterations = 5
""")
            r = agglo(["calibrate", "cal.toml"], d)
            self.assertEqual(r.returncode, 0, r.stderr)
            j = json.loads((d / "cal" / "calibration.json").read_text())
            impact = j["impact"]
            self.assertEqual(impact["status"], "converged", r.stderr)
            u = impact["unknowns"]["bond_viscous_ratio"]
            # the record (ctest's log keeps it): the fit's line and the interval
            print([line for line in r.stderr.splitlines() if "impact step " in line], u, file=sys.stderr)
            self.assertEqual(u["start"], 0.0)
            self.assertEqual(u["interval"], "profile")
            self.assertLessEqual(u["low"], HIDDEN, (u, r.stderr))
            self.assertGreaterEqual(u["high"], HIDDEN, (u, r.stderr))
            # an interval that says something: the start (no bond damping) lies outside it
            self.assertGreater(u["low"], u["start"], (u, r.stderr))
            self.assertFalse(u["low_open"])
            self.assertTrue(impact["compression"]["met"], impact["compression"])
            [t] = impact["targets"]
            self.assertEqual(t["quantity"], "damage_ratio")
            self.assertAlmostEqual(t["measured"], damage)
            self.assertEqual(len(t["per_replicate"]), 8)
            self.assertGreater(impact["strength_level_uncertainty"], 0.0)
            # the material of both steps, usable as [material] file
            material = (d / "cal" / "material.toml").read_text()
            self.assertIn("Impact step (converged", material)
            bond = tomllib.loads(material)["material"]["bond"]
            for k in ("normal", "shear", "rotational"):
                self.assertAlmostEqual(bond[f"viscous_ratio_{k}"], u["value"], delta=1e-3 * max(u["value"], 1e-3))
            with open(d / "cal" / "impact_iterations.csv") as f:
                rows = list(csv.DictReader(f))
            self.assertEqual(len(rows), impact["evaluations"])
            self.assertIn("bond_viscous_ratio", rows[0])

    def test_impact_targets_without_an_impact_case_are_refused(self):
        with tempfile.TemporaryDirectory() as tmp:
            d = Path(tmp)
            (d / "uniaxial.toml").write_text(UNIAXIAL.replace("@COAL@", str(COAL)))
            base = """
[calibration]
uniaxial = "uniaxial.toml"
[calibration.targets]
youngs_modulus = 2e9
poisson_ratio = 0.2
ucs = 8e6
"""
            for extra, message in (
                ('[[calibration.targets.impact]]\nquantity = "damage_ratio"\nvalue = 0.2\n', "need [calibration.impact] case"),
                ('[[calibration.targets.impact]]\nquantity = "hardness"\nvalue = 0.2\n', "is not one of"),
                ('[[calibration.targets.impact]]\nquantity = "damage_ratio"\nvalue = 1.5\n', "lies in [0, 1]"),
                ('[[calibration.targets.impact]]\nquantity = "damage_ratio"\nvalue = 0.2\nspeed = 3\n', "speed"),
                ('[calibration.impact]\ncase = "uniaxial.toml"\n', "nothing to fit"),
            ):
                (d / "cal.toml").write_text(base + extra)
                r = agglo(["calibrate", "cal.toml"], d)
                self.assertEqual(r.returncode, 2, (extra, r.stderr))
                self.assertIn(message, r.stderr, extra)
                self.assertIn("cal.toml", r.stderr)


if __name__ == "__main__":
    unittest.main()
