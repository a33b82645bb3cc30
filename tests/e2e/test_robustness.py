#!/usr/bin/python3
"""End-to-end tests of what a run does with bad input, a full disk, a kill and a busy folder.

Each test is one defect a user met (the robustness issue): it fails on the code before the fix.
Run by ctest with AGGLO set to the built binary; every run has a timeout, so a hang fails the
test instead of stalling the suite."""
import fcntl
import json
import os
import random
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_cli import AGGLO, BASE_CASE, CAMPAIGN, ENV, PACKED_CASE, CaseDir, read_vtu_arrays  # noqa: E402

TIMEOUT = 60  # s: every input either runs or is refused long before this


def agglo(args, cwd=None, preexec=None, timeout=TIMEOUT):
    return subprocess.run([AGGLO, *args], capture_output=True, text=True, errors="replace", cwd=cwd, env=ENV,
                          timeout=timeout, preexec_fn=preexec)


class Case(CaseDir):
    """A small lattice ball (201 spheres) case in a temporary folder."""

    def __init__(self, text=BASE_CASE, csv_rows=None):
        super().__init__(text, csv_rows)

    def run(self, *extra, preexec=None, timeout=TIMEOUT):
        return agglo(["run", str(self.case), "--out", str(self.out), *extra], preexec=preexec, timeout=timeout)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class Refusals(unittest.TestCase):
    """Input that must be refused with exit 2, a message naming its cause, and within seconds."""

    def refuse(self, fragments, *extra, text=BASE_CASE, csv_rows=None):
        with Case(text, csv_rows) as case:
            r = case.run(*extra)
            self.assertEqual(r.returncode, 2, r.stderr)
            for f in fragments:
                self.assertIn(f, r.stderr)
            return r

    def test_material_file_that_is_a_folder(self):
        # it was accepted and the built-in defaults used (damage 0.42 instead of 0.01, exit 0)
        self.refuse(["material.file", "not a regular file"], "--set", "material.file=.")

    def test_particle_file_with_zero_rows_does_not_hang(self):
        with Case() as case:
            with h5py.File(case.dir / "empty.h5", "w") as f:
                g = f.create_group("particles")
                for name in ("position", "velocity", "angular_velocity"):
                    g.create_dataset(name, shape=(0, 3), dtype="f8")
                g.create_dataset("radius", shape=(0,), dtype="f8")
            for gap in ("1e-6", "0"):  # with a zero gap the cell grid looped for ever
                r = case.run("--overwrite", "--set", "specimen.file=empty.h5", "--set",
                             f"material.bond.installation_gap={gap}")
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertIn("no particles", r.stderr)

    def test_positions_that_overflow_the_extent(self):
        self.refuse(["particle 2", "farther than 1000 m"],
                    csv_rows="x,y,z,radius\n0,0,0,0.001\n1e308,0,0,0.001\n-1e308,0,0,0.001\n")

    def test_rotation_angle_that_overflows(self):
        text = BASE_CASE.replace('shape = "particles"\nfile = "ball.csv"',
                                 'shape = "cube"\nequivalent_diameter = 0.004\nradius_min = 0.4e-3\nradius_max = 0.6e-3')
        self.refuse(["impact.rotation_angle", "[-360, 360]"], "--set", "impact.rotation_angle=1e308", text=text)

    def test_deeply_dotted_keys_are_capped_before_parsing(self):
        deep = ".".join(["a"] * 50000)
        # a table header of tens of thousands of parts overflowed the parser's stack (SIGSEGV)
        self.refuse(["dotted parts"], text=BASE_CASE + f"\n[{deep}]\nx = 1\n")
        self.refuse(["dotted parts"], "--set", f"{deep}=1")
        self.refuse(["nested deeper"], text=BASE_CASE + "\n[output2]\nx = " + "[" * 50000 + "]" * 50000 + "\n")

    def test_time_step_that_underflows(self):
        self.refuse(["time step 0 s is not a positive finite step"], "--set",
                    "material.contact.stiffness_ratio=5e-324")

    def test_step_count_beyond_the_limit(self):
        self.refuse(["impact.duration", "limits.steps"], "--set", "impact.duration=1e308", "--set",
                    "output.frame_interval=1e306")
        self.refuse(["limits.steps", "2^53"], "--set", "limits.steps=1e17")

    def test_absurd_frame_interval_and_radius(self):
        self.refuse(["output.frame_interval", "limits.frames"], "--set", "output.frame_interval=5e-324")
        text = BASE_CASE.replace('shape = "particles"\nfile = "ball.csv"',
                                 'shape = "sphere"\nequivalent_diameter = 0.004\nradius_min = 5e-324\nradius_max = 0.6e-3')
        self.refuse(["specimen.radius_min", "limits.steps"], text=text)  # its time step, before packing
        self.refuse(["specimen.radius_min", "limits.particles"], text=text.replace("radius_max = 0.6e-3", "radius_max = 1e-8"))

    def test_density_in_the_wrong_unit(self):
        # 1.54 (g/cm^3) made packing blow up with advice about [time] step
        self.refuse(["material.density", "1.54 kg/m^3", "real solids"], "--set", "material.density=1.54")

    def test_min_neighbours_beyond_any_packing(self):
        # 4294967299 ran as 3 (cast to int)
        self.refuse(["specimen.min_neighbours", "out of range"], "--set", "specimen.min_neighbours=4294967299")

    def test_floaters_message_names_the_real_cause(self):
        text = BASE_CASE.replace('shape = "particles"\nfile = "ball.csv"',
                                 'shape = "cube"\nequivalent_diameter = 0.005\nradius_min = 0.4e-3\nradius_max = 0.6e-3\n'
                                 'min_neighbours = 20')
        r = self.refuse(["floater removal", "specimen.min_neighbours = 20"], text=text)
        self.assertNotIn("equivalent diameter is too small", r.stderr)

    def test_fuzz_findings(self):
        # integers a double cannot hold exactly threw "bad optional access" (exit 1)
        self.refuse(["impact.velocity", "beyond 10000 m/s"], "--set", "impact.velocity=9223372036854775807")
        self.refuse(["impact.angle", "out of range"], "--set", "impact.angle=9007199254740993")
        # a gap that bonds every pair in reach (hours of stepping), a wall a terametre away
        self.refuse(["material.bond.installation_gap", "beyond 0.001 m"], "--set", "material.bond.installation_gap=0.1")
        self.refuse(["impact.gap", "beyond 1000 m"], "--set", "impact.gap=1e12")
        # radii and speeds that overflow the grid or the time step, and an unreadable field echoed whole
        self.refuse(["particle 1", "radius 1e+308"], csv_rows="x,y,z,radius\n0,0,0,1e308\n")
        self.refuse(["particle 1", "speed 1e+308"], csv_rows="x,y,z,radius,vx\n0,0,0,0.001,1e308\n")
        r = self.refuse(["column 4 (radius)", "characters)"], csv_rows="x,y,z,radius\n0,0,0," + "1" * 100000 + "x\n")
        self.assertLess(len(r.stderr), 2000)

    def test_extreme_rotation_axis_keeps_the_specimen_whole(self):
        text = BASE_CASE.replace('shape = "particles"\nfile = "ball.csv"',
                                 'shape = "cube"\nequivalent_diameter = 0.004\nradius_min = 0.4e-3\nradius_max = 0.6e-3')
        bonds = []
        for axis in ("[1.0, 0.0, 0.0]", "[1e-200, 0.0, 0.0]", "[1e308, 0.0, 0.0]"):
            with Case(text.replace("duration = 1.2e-4", f"duration = 1e-6\nrotation_axis = {axis}\nrotation_angle = 30.0")) as case:
                r = case.run()
                self.assertEqual(r.returncode, 0, r.stderr)
                bonds.append(json.loads((case.out / "summary.json").read_text())["bonds_initial"])
        self.assertEqual(len(set(bonds)), 1, bonds)  # a squashed specimen bonded more pairs

    def test_particle_file_with_a_byte_order_mark(self):
        with Case(csv_rows="x,y,z,radius\n0,0,0.001,0.001\n") as case:
            case.csv.write_bytes(b"\xef\xbb\xbfx,y,z,radius\n0,0,0.001,0.001\n")
            r = case.run()
            self.assertEqual(r.returncode, 0, r.stderr)

    def test_unknown_empty_table(self):
        self.refuse(["bogus", "not a known table"], text=BASE_CASE + "\n[bogus]\n")

    def test_lab_test_strained_in_a_few_steps(self):
        text = BASE_CASE.replace('shape = "particles"\nfile = "ball.csv"',
                                 'shape = "cylinder"\ndiameter = 0.004\nradius_min = 0.4e-3\nradius_max = 0.6e-3')
        text += '\n[test]\nkind = "uniaxial"\nstrain_rate = 1e9\n'
        self.refuse(["test.strain_rate", "lower test.strain_rate"], text=text)

    def test_usage_errors_exit_2(self):
        for args in (["run", "missing.toml"], ["run", "--bogus"], ["frobnicate"], []):
            r = agglo(args)
            self.assertEqual(r.returncode, 2, (args, r.stderr))

    def test_output_folder_that_is_a_file(self):
        with Case() as case:
            case.out.write_text("a file, not a folder")
            r = case.run()
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("cannot create the output folder", r.stderr)


class CommandLine(unittest.TestCase):
    def test_threads_quiet_and_batch_progress(self):
        with Case() as case:
            r = case.run("--threads", "1", "-q")
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(r.stderr, "")
            s = json.loads((case.out / "summary.json").read_text())
            self.assertEqual(s["threads"], 1)
            self.assertEqual(s["provenance"]["threads"], 1)
            # stderr is a pipe here, as in a batch job: a progress line every 10 %, with an ETA
            r = case.run("--overwrite", "--threads", "2")
            lines = [l for l in r.stderr.splitlines() if " %" in l and "ETA" in l]
            self.assertEqual([int(l.split()[1]) for l in lines], list(range(10, 101, 10)), r.stderr)
            self.assertEqual(json.loads((case.out / "summary.json").read_text())["threads"], 2)


class Check(unittest.TestCase):
    def test_check_estimates_without_packing(self):
        root = Path(__file__).resolve().parents[2]
        start = time.monotonic()
        r = agglo(["check", str(root / "configs" / "cases" / "default.toml")])
        self.assertEqual(r.returncode, 0, r.stderr)
        self.assertLess(time.monotonic() - start, 5.0)  # no packing: the default sphere packs in tens of seconds
        lines = {l.split()[0]: l for l in r.stdout.splitlines() if l.strip()}
        # the packed default sphere holds 2,516 (README): the estimate from volume and radii is within 25 %
        particles = float(lines["particles"].split()[2])
        self.assertLess(abs(particles / 2516 - 1), 0.25, r.stdout)
        # its auto step is estimated at about 3 x the packed specimen's 2.07e-8 s
        step = float(lines["time"].split()[2])
        self.assertTrue(2.07e-8 < step < 10 * 2.07e-8, r.stdout)
        self.assertIn("valid", r.stdout)
        r = agglo(["check", str(root / "configs" / "cases" / "default.toml"), "--set", "impact.velocity=-1"])
        self.assertEqual(r.returncode, 2)
        self.assertIn("impact.velocity", r.stderr)


class FolderOwnership(unittest.TestCase):
    def test_a_folder_with_an_earlier_run_is_refused_or_overwritten(self):
        with Case() as case:
            r = case.run("--set", "output.frame_interval=2e-5")
            self.assertEqual(r.returncode, 0, r.stderr)
            frames_before = len(list((case.out / "frames").glob("*.vtu")))
            (case.out / "summary.json.tmp").write_text("a half-written file of a killed run")
            r = case.run()
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("--overwrite", r.stderr)
            self.assertEqual(json.loads((case.out / "summary.json").read_text())["status"], "completed")
            # the shorter run's folder holds its own frames only, not the earlier run's
            r = case.run("--overwrite", "--set", "impact.duration=4e-5")
            self.assertEqual(r.returncode, 0, r.stderr)
            frames_after = sorted((case.out / "frames").glob("*.vtu"))
            self.assertLess(len(frames_after), frames_before)
            listed = (case.out / "particles.pvd").read_text().count("<DataSet")
            self.assertEqual(len(frames_after), 2 * listed)
            self.assertFalse((case.out / "summary.json.tmp").exists())

    def test_a_second_run_into_a_busy_folder_is_refused(self):
        with Case() as case:
            case.out.mkdir()
            with open(case.out / ".agglo.lock", "w") as lock:  # as a running agglo holds it
                fcntl.flock(lock, fcntl.LOCK_EX)
                r = case.run()
            self.assertEqual(r.returncode, 2, r.stderr)
            self.assertIn("in use by another agglo run", r.stderr)
            self.assertFalse((case.out / "summary.json").exists())
            self.assertEqual(case.run().returncode, 0)  # released: it runs


class FullDisk(unittest.TestCase):
    """A file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored) fails writes as a full disk does."""

    def test_a_full_disk_ends_cleanly_naming_the_first_failed_write(self):
        for limit in (20_000, 200_000):
            def limited(limit=limit):
                signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
                resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
            with Case() as case:
                r = case.run("--set", "output.frame_interval=1e-5", preexec=limited)
                # it crashed in HDF5's cleanup at exit (SIGSEGV), naming summary.json.tmp
                self.assertEqual(r.returncode, 5, (limit, r.returncode, r.stderr))
                first = [l for l in r.stderr.splitlines() if "error:" in l][0]
                self.assertIn("File too large", first)
                self.assertTrue("series.h5" in first or ".vtu" in first, first)
                self.assertNotIn("summary.json", first)
                s = json.loads((case.out / "summary.json").read_text())
                self.assertEqual(s["status"], "failed")
                self.assertIn("File too large", s["error"])


class Kill(unittest.TestCase):
    def test_sigkill_at_random_moments_leaves_every_file_readable(self):
        # series.h5 was unreadable until its first 4,096-row chunk was flushed
        rng = random.Random(15)
        with Case() as case:
            for trial in range(5):
                shutil.rmtree(case.out, ignore_errors=True)
                p = subprocess.Popen([AGGLO, "run", str(case.case), "--out", str(case.out), "--set",
                                      "impact.duration=2e-3", "--set", "output.frame_interval=1e-4"],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                     env={**ENV, "OMP_NUM_THREADS": "1"})
                start = time.monotonic()
                while not (case.out / "series.h5").exists():
                    self.assertLess(time.monotonic() - start, TIMEOUT)
                    time.sleep(0.002)
                time.sleep(rng.uniform(0.0, 1.5) if trial else 0.0)
                p.kill()
                p.wait()
                with h5py.File(case.out / "series.h5", "r") as f:
                    lengths = {len(f["/series"][k]) for k in f["/series"]}
                    self.assertEqual(len(lengths), 1, lengths)
                    t = f["/series/time"][:]
                    self.assertTrue(np.all(np.diff(t) > 0))
                s = json.loads((case.out / "summary.json").read_text())
                self.assertIn(s["status"], ("running", "completed"))
                tomllib.loads((case.out / "case.resolved.toml").read_text())
                for pvd in ("particles.pvd", "bonds.pvd"):
                    if (case.out / pvd).exists():
                        listed = (case.out / pvd).read_text()
                        for frame in sorted((case.out / "frames").glob(pvd.split(".")[0] + "_*.vtu")):
                            if frame.name in listed:
                                self.assertGreater(len(read_vtu_arrays(frame)), 0)


class CampaignKill(unittest.TestCase):
    """A campaign killed (its whole process group, as a cluster's job kill does) at a random
    moment resumes to the campaign.csv of an uninterrupted campaign, timings aside."""

    @staticmethod
    def table(path):
        lines = path.read_text().splitlines()
        header = lines[0].split(",")
        keep = [k for k, h in enumerate(header) if "seconds" not in h]
        return [[row.split(",")[k] for k in keep] for row in lines]

    def test_a_killed_campaign_resumes_to_the_same_table(self):
        with Case(PACKED_CASE.replace("@SHAPE@", "sphere").replace("@MODE@", "face"), csv_rows="x,y,z,radius\n") as case:
            campaign = case.dir / "campaign.toml"
            # --out, --jobs and the thread budget (OMP_NUM_THREADS) from the command line
            campaign.write_text(CAMPAIGN)
            r = subprocess.run([AGGLO, "campaign", str(campaign), "--out", str(case.dir / "whole"), "--jobs", "1"],
                               capture_output=True, text=True, env={**ENV, "OMP_NUM_THREADS": "2"}, timeout=600)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("1 cases at once, 2 threads each (budget 2)", r.stderr)
            self.assertEqual(len([l for l in r.stderr.splitlines() if " done in " in l and "ETA" in l]), 3 + 2, r.stderr)
            self.assertFalse((case.dir / "campaign").exists())
            whole = self.table(case.dir / "whole" / "campaign.csv")
            campaign.write_text(CAMPAIGN.replace('out = "campaign"', 'out = "killed"'))
            rng = random.Random(21)
            for delay in (rng.uniform(2.0, 6.0), rng.uniform(0.5, 2.0)):
                p = subprocess.Popen([AGGLO, "campaign", str(campaign)], stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, env=ENV, start_new_session=True)
                time.sleep(delay)
                if p.poll() is None:
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait()
            r = agglo(["campaign", str(campaign)], timeout=600)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(self.table(case.dir / "killed" / "campaign.csv"), whole)


class Outputs(unittest.TestCase):
    def test_invalid_utf8_from_a_csv_field_keeps_the_summary_valid_utf8(self):
        with Case(csv_rows="x,y,z,radius\n0,0,0,\xff\xfe\n") as case:
            case.csv.write_bytes(b"x,y,z,radius\n0,0,0,\xff\xfe\n")
            r = case.run()
            self.assertEqual(r.returncode, 2)
            raw = (case.out / "summary.json").read_bytes() if (case.out / "summary.json").exists() else b"{}"
            json.loads(raw.decode("utf-8"))  # strict: raises on invalid UTF-8

    def test_an_energy_balance_error_beyond_its_bound_is_reported(self):
        # a step just inside the stability limit (1.9 x critical) runs, but its energy balance
        # error (about 6e-2 of the input) is beyond the stated 1e-2: said in the summary and on stderr
        with Case() as case:
            r = case.run("--set", "time.step=1.9e-7")
            self.assertEqual(r.returncode, 0, r.stderr)
            s = json.loads((case.out / "summary.json").read_text())
            self.assertGreater(s["energy_balance_error"], 1e-2)
            self.assertIn("energy balance error", s["warnings"])
            self.assertIn("warning: the energy balance error", r.stderr)
            self.assertEqual(case.run("--overwrite").returncode, 0)  # the default step: within the bound, no warning
            s = json.loads((case.out / "summary.json").read_text())
            self.assertLess(s["energy_balance_error"], 1e-2)
            self.assertNotIn("warnings", s)

    def test_fragment_history_is_the_breakage_tree_of_every_frame(self):
        with Case() as case:
            self.assertEqual(case.run("--set", "output.frame_interval=3e-5").returncode, 0)
            in_run = (case.out / "fragments_history.csv").read_text()
            # series.h5 holds the same table (issue 16), read with h5py: ids and counts as integers
            import h5py
            with h5py.File(case.out / "series.h5", "r") as f:
                g = f["fragment_history"]
                table = {k: g[k][()] for k in g}
                units = {k: g[k].attrs["units"].decode() if isinstance(g[k].attrs["units"], bytes) else g[k].attrs["units"]
                         for k in g}
            csv_rows = [l.split(",") for l in in_run.splitlines()[1:]]
            header = in_run.splitlines()[0].split(",")
            self.assertEqual(sorted(table), sorted(header))
            self.assertEqual(units["mass"], "kg")
            self.assertEqual(units["velocity_z"], "m/s")
            for name in ("fragment_id", "particles", "parent_fragment"):
                self.assertEqual(table[name].dtype.kind, "i", name)
            for k, name in enumerate(header):
                for row, value in zip(csv_rows, table[name]):
                    if name == "parent_fragment" and row[k] == "":
                        self.assertEqual(value, -1)  # no frame before
                    else:
                        self.assertEqual(float(row[k]), float(value), name)
            # a second method: agglo fragments relabels the saved frames
            self.assertEqual(agglo(["fragments", str(case.out)]).returncode, 0)
            self.assertEqual((case.out / "fragments_history.csv").read_text(), in_run)
            rows = [l.split(",") for l in in_run.splitlines()[1:]]
            times = sorted({float(r[0]) for r in rows})
            listed = (case.out / "particles.pvd").read_text().count("<DataSet")
            self.assertEqual(len(times), listed)
            ids_before = None
            for t in times:
                frame = [r for r in rows if float(r[0]) == t]
                self.assertEqual(sum(int(r[2]) for r in frame), 201)  # every particle in one fragment
                self.assertAlmostEqual(sum(float(r[3]) for r in frame), float(rows[0][3]), delta=1e-15)
                for r in frame:
                    if ids_before is None:
                        self.assertEqual(r[8], "")
                    else:
                        self.assertIn(int(r[8]), ids_before)  # a parent is a fragment of the frame before
                        if int(r[1]) in ids_before:
                            self.assertEqual(int(r[8]), int(r[1]))  # a persisting fragment is its own parent
                ids_before = {int(r[1]) for r in frame}
            last = {int(r[1]): r for r in rows if float(r[0]) == times[-1]}
            lines = (case.out / "fragments.csv").read_text().splitlines()
            final = [l.split(",") for l in lines[1:]]
            # a debris particle has no hull: its sphericity is an empty field, not 0
            k = lines[0].split(",").index("hull_sphericity")
            self.assertTrue(any(f[1] == "1" for f in final))
            for f in final:
                if f[1] == "1":
                    self.assertEqual(f[k], "")
                elif float(f[lines[0].split(",").index("hull_volume")]) > 0:
                    self.assertGreater(float(f[k]), 0)
            self.assertEqual(sorted(last), sorted(int(f[0]) for f in final))
            for f in final:
                self.assertEqual(int(last[int(f[0])][2]), int(f[1]))
                self.assertEqual(float(last[int(f[0])][3]), float(f[2]))

    def test_size_distribution_by_hand(self):
        with Case() as case:
            self.assertEqual(case.run("--set", "impact.velocity=30").returncode, 0)
            s = json.loads((case.out / "summary.json").read_text())
            frags = [l.split(",") for l in (case.out / "fragments.csv").read_text().splitlines()[1:]]
            mass = np.array([float(f[2]) for f in frags])
            size = np.array([float(f[3]) for f in frags])
            d0, d = s["original_diameter"], s["resolution_limit"]
            self.assertAlmostEqual(d, 1e-3, delta=1e-12)  # the lattice ball's spheres: R 0.5 mm
            rows = [l.split(",") for l in (case.out / "size_distribution.csv").read_text().splitlines()[1:]]
            for k, r in enumerate(rows):
                x = float(r[0])
                self.assertAlmostEqual(x, d0 * 2 ** (-k / 2), delta=1e-15 * d0)
                self.assertAlmostEqual(float(r[2]), min(1.0, mass[size < x].sum() / mass.sum()), places=12)
                self.assertEqual(int(r[3]), int(x >= 2 * d))
            self.assertLess(float(rows[-1][0]), d)
            self.assertAlmostEqual(sum(float(r[1]) for r in rows) + float(rows[-1][2]), 1.0, places=12)
            for n in (2, 4, 10, 25, 50, 75):
                t = s["t_family"][f"t{n}"]
                if d0 / n >= 2 * d:
                    self.assertAlmostEqual(t, mass[size < d0 / n].sum() / mass.sum(), places=12)
                else:
                    self.assertIsNone(t)
            # Rosin-Rammler by least squares on the resolved sieves with 0 < P < 1
            pts = [(float(r[0]), float(r[2])) for r in rows if int(r[3]) and 0 < float(r[2]) < 1]
            if len(pts) >= 2:
                x = np.log([p[0] for p in pts])
                y = np.log(-np.log1p(-np.array([p[1] for p in pts])))
                n, b = np.polyfit(x, y, 1)
                self.assertAlmostEqual(s["rosin_rammler_n"], n, places=9)
                self.assertAlmostEqual(s["rosin_rammler_x63"], np.exp(-b / n), delta=1e-9 * d0)
            else:
                self.assertIsNone(s["rosin_rammler_n"])
            # Gates-Gaudin-Schuhmann, P = (x / k)^m, on the same sieves: ln P on ln x
            if len(pts) >= 2:
                m, b = np.polyfit(np.log([p[0] for p in pts]), np.log([p[1] for p in pts]), 1)
                self.assertAlmostEqual(s["gates_gaudin_schuhmann_m"], m, places=9)
                self.assertAlmostEqual(s["gates_gaudin_schuhmann_k"], np.exp(-b / m), delta=1e-9 * d0)
            else:
                self.assertIsNone(s["gates_gaudin_schuhmann_m"])

    def test_summary_records_the_config_hash(self):
        with Case() as case:
            self.assertEqual(case.run().returncode, 0)
            a = json.loads((case.out / "summary.json").read_text())["config_hash"]
            self.assertEqual(len(a), 16)
            self.assertEqual(case.run("--overwrite").returncode, 0)
            self.assertEqual(json.loads((case.out / "summary.json").read_text())["config_hash"], a)
            self.assertEqual(case.run("--overwrite", "--set", "impact.velocity=21").returncode, 0)
            self.assertNotEqual(json.loads((case.out / "summary.json").read_text())["config_hash"], a)


class Provenance(unittest.TestCase):
    def test_every_output_names_its_version_commit_and_command(self):
        r = agglo(["--version"])
        self.assertEqual(r.returncode, 0, r.stderr)
        words = r.stdout.split()
        self.assertEqual(words[0], "agglo")
        commit = subprocess.run(["git", "-C", str(Path(__file__).resolve().parents[2]), "rev-parse", "--short=12",
                                 "HEAD"], capture_output=True, text=True).stdout.strip()
        if commit:  # a checkout: the build's commit is HEAD (dirty or not)
            self.assertIn(commit, r.stdout)
        with Case() as case:
            self.assertEqual(case.run("--set", "impact.velocity=19").returncode, 0)
            s = json.loads((case.out / "summary.json").read_text())
            p = s["provenance"]
            self.assertEqual(p["version"], words[1])
            self.assertIn(p["commit"], r.stdout)
            self.assertIn("impact.velocity=19", p["command_line"])
            self.assertIn(str(case.case), p["command_line"])
            self.assertRegex(p["date"], r"^\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ$")
            self.assertEqual(p["host"], os.uname().nodename)
            self.assertGreaterEqual(p["threads"], 1)
            self.assertEqual(s["units"]["max_wall_force"], "N")
            self.assertEqual(s["units"]["time_step"], "s")
            numeric = [k for k, v in s.items() if isinstance(v, (int, float)) and not isinstance(v, bool)]
            self.assertEqual([k for k in numeric if k not in s["units"]], [])
            with h5py.File(case.out / "series.h5", "r") as f:
                attrs = {k: (v.decode() if isinstance(v, bytes) else str(v)) for k, v in f.attrs.items()}
            self.assertEqual(attrs["agglo_commit"], p["commit"])
            self.assertEqual(attrs["command_line"], p["command_line"])
            self.assertEqual(attrs["config_hash"], s["config_hash"])
            head = (case.out / "case.resolved.toml").read_text().splitlines()
            self.assertTrue(head[0].startswith("# written by agglo " + p["version"]), head[0])
            self.assertIn(p["command_line"], head[1])


if __name__ == "__main__":
    unittest.main()
