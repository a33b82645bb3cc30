#!/usr/bin/python3
"""`agglo validate` on impact measurements (issue 19): a hidden effect in impact data is named and
recovered, and impact data with nothing hidden name nothing.

The "measured" damage ratios are made by `agglo run` on the validation's impact base
(configs/validation/impact.toml: 6 mm coal spheres of about 140 primary spheres) on packings the
analysis never sees (seeds 101 and up; the analysis simulates 1 to 4), with 0.005 of Gaussian
noise added to each (not told to validate). The hidden effect is the bonds' rate dependence,
rate_coefficient C = 0.2 (a dynamic increase factor 1 + C log10(rate / 1 /s) on the bond strengths
at each bond's own strain rate): at 14-40 m/s it lowers the damage ratio from about 0.03-0.62 to
0.01-0.32, little at 14 m/s (where little breaks either way) and more at the higher velocities,
which a recalibrated level (an offset of the damage ratio) cannot follow. The null data set is the same conditions without it. The analysis' simulations are
shared: the null validation starts from a copy of the hidden one's folder (its runs resume).
About 4 minutes on 2 cores."""
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import unittest
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_cli import AGGLO, ENV, ROOT  # noqa: E402

BASE = ROOT / "configs" / "validation" / "impact.toml"
VELOCITIES = (14, 20, 26, 33, 40)
REPEATS = 4
HIDDEN_C = 0.2
NOISE = 0.005


def measure(folder, hidden_c):
    """The measurement file: REPEATS lumps per velocity on seeds 101..., damage ratio + noise."""
    jobs = [(v, r) for v in VELOCITIES for r in range(REPEATS)]

    def one(job):
        v, r = job
        seed = 101 + r
        out = folder / f"data_c{hidden_c}" / f"v{v}_s{seed}"
        p = subprocess.run([AGGLO, "run", str(BASE), "-q", "--out", str(out), "--overwrite",
                            "--set", f"impact.velocity={v}", "--set", f"material.bond.rate_coefficient={hidden_c}",
                            "--set", f"specimen.seed={seed}", "--set", f"specimen.cache={folder / f'pack_{seed}.h5'}"],
                           capture_output=True, text=True, env={**ENV, "OMP_NUM_THREADS": "1"}, timeout=600)
        assert p.returncode == 0, p.stderr
        return json.loads((out / "summary.json").read_text())["damage_ratio"]

    # the packs first (one per seed, shared by the velocities), then the runs two at a time
    with ThreadPoolExecutor(2) as pool:
        list(pool.map(one, [(VELOCITIES[0], r) for r in range(REPEATS)]))
        damage = list(pool.map(one, jobs))
    noise = random.Random(19)
    rows = ["test,shape,mode,velocity,size,repeat,damage_ratio"]
    for (v, r), d in zip(jobs, damage):
        rows.append(f"impact,sphere,face,{v},0.006,{r + 1},{max(0.0, d + NOISE * noise.gauss(0.0, 1.0))!r}")
    path = folder / f"impact_c{hidden_c}.csv"
    path.write_text("\n".join(rows) + "\n")
    return path, damage


def validate(data, out):
    p = subprocess.run([AGGLO, "validate", str(data), "--out", str(out), "--seeds", "1", "2", "3", "4",
                        "--fit", "all", "--extensions", "weibull", "rate", "--parallel", "2"],
                       capture_output=True, text=True, env={**ENV, "OMP_NUM_THREADS": "1"}, timeout=1500)
    assert p.returncode == 0, p.stderr
    return json.loads((out / "validation.json").read_text()), p.stderr


class ImpactValidation(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.tmp = tempfile.TemporaryDirectory()
        folder = Path(cls.tmp.name)
        cls.hidden_data, cls.hidden_damage = measure(folder, HIDDEN_C)
        cls.null_data, cls.null_damage = measure(folder, 0)
        cls.hidden, _ = validate(cls.hidden_data, folder / "hidden")
        shutil.copytree(folder / "hidden", folder / "null")
        cls.null, cls.null_log = validate(cls.null_data, folder / "null")
        for name, v in (("hidden", cls.hidden), ("null", cls.null)):
            for e in v["extensions"]:
                print(f"{name}: {e['extension']} {e['estimate']} [{e['estimate_low']}, {e['estimate_high']}] gain "
                      f"{e['gain']:.4g} +- {e['gain_std']:.4g} (conditions {e['gain_std_conditions']:.4g}, data "
                      f"{e['gain_std_data']:.4g}) accepted {e['accepted']}", file=sys.stderr)

    @classmethod
    def tearDownClass(cls):
        cls.tmp.cleanup()

    def test_the_hidden_rate_effect_is_named_and_recovered(self):
        v = self.hidden
        # the effect is there: every velocity's mean damage lower than without it, on the same packings
        n = REPEATS
        for k, velocity in enumerate(VELOCITIES):
            hidden = sum(self.hidden_damage[k * n:(k + 1) * n]) / n
            null = sum(self.null_damage[k * n:(k + 1) * n]) / n
            self.assertLess(hidden, null, velocity)
        self.assertEqual(v["named_cause"], "rate", v["conclusion"])
        rate = next(e for e in v["extensions"] if e["extension"] == "rate")
        self.assertTrue(rate["accepted"])
        self.assertGreater(rate["gain"], rate["acceptance_threshold"] * rate["gain_std"])
        # recovered: the fitted C within a factor 2 of the hidden 0.2, and the hidden value in its
        # stated range (the scan's grid ends at 0.4)
        self.assertGreater(rate["estimate"], 0.1)
        self.assertLess(rate["estimate"], 0.4)
        self.assertLessEqual(rate["estimate_low"], HIDDEN_C)
        self.assertGreaterEqual(rate["estimate_high"], HIDDEN_C)
        weibull = next(e for e in v["extensions"] if e["extension"] == "weibull")
        self.assertFalse(weibull["accepted"])
        # the velocity trend test sees the impact residuals (differences of the damage ratio)
        trend = next(t for t in v["cause_tests"] if t["name"] == "rate_trend")
        self.assertTrue(trend["applicable"], trend)

    def test_null_impact_data_name_nothing(self):
        v = self.null
        self.assertEqual(v["named_cause"], "", v["conclusion"])
        for e in v["extensions"]:
            self.assertTrue(e["fitted"], e["extension"])
            self.assertFalse(e["accepted"], e)
        # the analysis' simulations were the hidden validation's: none ran again
        self.assertEqual(v["simulations"], self.hidden["simulations"])
        self.assertIn("already completed", self.null_log)


if __name__ == "__main__":
    unittest.main()
