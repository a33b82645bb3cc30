#!/usr/bin/python3
"""End-to-end tests of checkpoints and restarts (the robustness issue, "a run that can be continued").

The test of a restart is that continuing from a checkpoint gives what the uninterrupted run gives,
bit for bit: every summary number, every series row, every frame and image, the fragment tables.
The checkpointed runs are stopped as a user's runs are stopped (SIGTERM from a cluster's wall-time
limit, SIGKILL of a campaign's process group), at a moment the test does not choose."""
import filecmp
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import unittest
from pathlib import Path

import h5py
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_cli import AGGLO, COAL, ENV  # noqa: E402

TIMEOUT = 300

# a 6 mm sphere of ~130 spheres: a few seconds on one thread, long enough to be stopped half-way
CASE = """
[material]
file = "@COAL@"

[specimen]
shape = "sphere"
equivalent_diameter = 6e-3
seed = 3
cache = "packed.h5"

[impact]
velocity = 20.0
duration = 1.5e-3

[output]
frame_interval = 2e-5
render = true
image_width = 160
image_height = 120
"""

# what differs between two runs of one case by nature: timings and the command that ran it
VOLATILE = {"wall_clock_seconds", "loop_seconds", "particle_steps_per_second", "phase_seconds", "provenance",
            "render_seconds", "render_wait_seconds", "threads"}


def agglo(args, timeout=TIMEOUT, threads=1):
    return subprocess.run([AGGLO, *args], capture_output=True, text=True, env={**ENV, "OMP_NUM_THREADS": str(threads)},
                          timeout=timeout)


class Folder:
    def __init__(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)
        self.case = self.dir / "case.toml"
        self.case.write_text(CASE.replace("@COAL@", str(COAL)))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.tmp.cleanup()


def stop_half_way(folder, out, sig=signal.SIGTERM, extra=()):
    """Starts a run and sends `sig` once it is stepping: at its first progress line (10 %)."""
    p = subprocess.Popen([AGGLO, "run", str(folder.case), "--out", str(out), *extra], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env={**ENV, "OMP_NUM_THREADS": "1"})
    lines = []
    for line in p.stderr:
        lines.append(line)
        if " %  t = " in line:
            break
    p.send_signal(sig)
    _, rest = p.communicate(timeout=TIMEOUT)
    return p.returncode, "".join(lines) + rest


class Restart(unittest.TestCase):
    maxDiff = None

    def assert_same_run(self, a, b):
        sa = json.loads((a / "summary.json").read_text())
        sb = json.loads((b / "summary.json").read_text())
        self.assertEqual(sa["status"], "completed")
        self.assertEqual({k: v for k, v in sa.items() if k not in VOLATILE},
                         {k: v for k, v in sb.items() if k not in VOLATILE})
        with h5py.File(a / "series.h5", "r") as fa, h5py.File(b / "series.h5", "r") as fb:
            self.assertEqual(sorted(fa["/series"]), sorted(fb["/series"]))
            for k in fa["/series"]:
                x, y = fa["/series"][k][:], fb["/series"][k][:]
                self.assertEqual(x.shape, y.shape, k)
                self.assertTrue(np.array_equal(x, y, equal_nan=True), k)
        for sub in ("frames", "images"):
            names = sorted(p.name for p in (a / sub).iterdir())
            self.assertEqual(names, sorted(p.name for p in (b / sub).iterdir()), sub)
            self.assertGreater(len(names), 10)
            differ = [n for n in names if not filecmp.cmp(a / sub / n, b / sub / n, shallow=False)]
            self.assertEqual(differ, [], sub)
        for name in ("particles.pvd", "bonds.pvd", "fragments.csv", "fragments_history.csv", "size_distribution.csv"):
            self.assertTrue(filecmp.cmp(a / name, b / name, shallow=False), name)

    def test_stopped_runs_continue_bit_identical(self):
        with Folder() as f:
            # every run below reloads the packed specimen (the summaries record how it was made)
            r = agglo(["pack", str(f.case)])
            self.assertEqual(r.returncode, 0, r.stderr)
            whole = f.dir / "whole"
            r = agglo(["run", str(f.case), "--out", str(whole), "-q"])
            self.assertEqual(r.returncode, 0, r.stderr)
            # the final state is a checkpoint too; h5py reads every array of it
            [final] = sorted((whole / "checkpoints").glob("checkpoint_*.h5"))
            with h5py.File(final, "r") as h:
                self.assertEqual(h.attrs["final"].decode() if isinstance(h.attrs["final"], bytes) else h.attrs["final"],
                                 "true")
                n = json.loads((whole / "summary.json").read_text())["particles"]
                self.assertEqual(h["/simulation/particles/position"].shape, (n, 3))
                self.assertEqual(int(h.attrs["step"]), json.loads((whole / "summary.json").read_text())["steps"])

            # SIGTERM: a checkpoint, an "interrupted" summary naming it, exit 128 + 15
            stopped = f.dir / "stopped"
            code, err = stop_half_way(f, stopped)
            self.assertEqual(code, 128 + signal.SIGTERM, err)
            self.assertIn("agglo resume", err)
            s = json.loads((stopped / "summary.json").read_text())
            self.assertEqual(s["status"], "interrupted")
            self.assertTrue(Path(s["checkpoint"]).is_file())
            copy = f.dir / "copy"
            shutil.copytree(stopped, copy)

            # continued in place, on two threads: the whole run, bit for bit
            r = agglo(["resume", str(stopped), "-q"], threads=2)
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assert_same_run(whole, stopped)

            # continued into a new folder, which then holds the whole run from t = 0
            new = f.dir / "new"
            r = agglo(["run", str(f.case), "--out", str(new), "--restart", str(copy), "-q"])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assert_same_run(whole, new)

            # a finished run continued to a longer duration is the longer run
            longer = f.dir / "longer"
            r = agglo(["run", str(f.case), "--out", str(longer), "-q", "--set", "impact.duration=1.8e-3"])
            self.assertEqual(r.returncode, 0, r.stderr)
            r = agglo(["resume", str(whole), "-q", "--set", "impact.duration=1.8e-3"])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assert_same_run(longer, whole)

    def test_checkpoints_that_cannot_continue_a_run_are_refused(self):
        with Folder() as f:
            done = f.dir / "done"
            r = agglo(["run", str(f.case), "--out", str(done), "-q", "--set", "output.render=false",
                       "--set", "impact.duration=2e-4"])
            self.assertEqual(r.returncode, 0, r.stderr)
            before = (done / "summary.json").read_text()

            def refused(args, *fragments):
                r = agglo(args)
                self.assertEqual(r.returncode, 2, r.stderr)
                for x in fragments:
                    self.assertIn(x, r.stderr)

            # another config: only impact.duration and [limits] may change
            refused(["run", str(f.case), "--out", str(f.dir / "a"), "--restart", str(done), "--set",
                     "output.render=false", "--set", "impact.velocity=5"], "another config", "impact.duration")
            refused(["resume", str(done), "--set", "material.bond.tensile_strength=1e6"], "another config")
            # a duration shorter than the checkpoint's step
            refused(["resume", str(done), "--set", "impact.duration=1e-4"], "beyond the")
            # the folder itself: that is agglo resume
            refused(["run", str(f.case), "--out", str(done), "--restart", str(done), "--set", "output.render=false"],
                    "agglo resume")
            # another build: the commit differs
            other = f.dir / "other"
            shutil.copytree(done, other)
            [ck] = sorted((other / "checkpoints").glob("*.h5"))
            with h5py.File(ck, "r+") as h:
                h.attrs["agglo_commit"] = np.bytes_("0123456789ab")
            refused(["resume", str(other)], "not by this build", "0123456789ab")
            # no checkpoint: a folder without one, a laboratory test (which writes none)
            (other / "checkpoints" / ck.name).unlink()
            refused(["resume", str(other)], "no checkpoint")
            refused(["resume", str(f.dir)], "no case.resolved.toml")
            # nothing written by a refusal: the finished run's summary is as it was
            self.assertEqual((done / "summary.json").read_text(), before)

    def test_checkpoints_rotate(self):
        with Folder() as f:
            out = f.dir / "out"
            r = agglo(["run", str(f.case), "--out", str(out), "-q", "--set", "output.render=false", "--set",
                       "output.checkpoint_interval=0.05", "--set", "output.checkpoint_keep=2"])
            self.assertEqual(r.returncode, 0, r.stderr)
            kept = sorted((out / "checkpoints").iterdir())
            self.assertEqual(len(kept), 2, kept)  # the newest periodic one and the final state
            self.assertFalse([p for p in kept if p.suffix != ".h5"])
            # the keys do not change the run: left out of the config hash
            plain = f.dir / "plain"
            r = agglo(["run", str(f.case), "--out", str(plain), "-q", "--set", "output.render=false"])
            self.assertEqual(r.returncode, 0, r.stderr)
            a, b = (json.loads((d / "summary.json").read_text()) for d in (out, plain))
            self.assertEqual(a["config_hash"], b["config_hash"])
            self.assertEqual(a["damage_ratio"], b["damage_ratio"])

    def test_a_killed_campaign_case_resumes_from_its_checkpoint(self):
        with Folder() as f:
            campaign = f.dir / "campaign.toml"
            campaign.write_text("""
[campaign]
base = "case.toml"
out = "@OUT@"
shapes = ["sphere"]
modes = ["face"]
velocities = [20.0]
seeds = [3]

[set]
"output.render" = false
"output.checkpoint_interval" = 0.2
""")
            def table(name):
                lines = (f.dir / name / "campaign.csv").read_text().splitlines()
                header = lines[0].split(",")
                keep = [k for k, h in enumerate(header) if "seconds" not in h]
                return [[row.split(",")[k] for k in keep] for row in lines]

            text = campaign.read_text()
            campaign.write_text(text.replace("@OUT@", "whole"))
            r = agglo(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 0, r.stderr)
            campaign.write_text(text.replace("@OUT@", "killed"))
            p = subprocess.Popen([AGGLO, "campaign", str(campaign)], stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, env={**ENV, "OMP_NUM_THREADS": "1"}, start_new_session=True)
            start = time.monotonic()
            while not list((f.dir / "killed" / "cases").glob("*/checkpoints/checkpoint_*.h5")):
                self.assertLess(time.monotonic() - start, TIMEOUT)
                self.assertIsNone(p.poll(), "the campaign ended before its case wrote a checkpoint")
                time.sleep(0.01)
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
            r = agglo(["campaign", str(campaign)])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertIn("resumed from its checkpoint", r.stderr)
            self.assertEqual(table("killed"), table("whole"))
            [a] = (f.dir / "whole" / "cases").iterdir()
            b = f.dir / "killed" / "cases" / a.name
            with h5py.File(a / "series.h5", "r") as fa, h5py.File(b / "series.h5", "r") as fb:
                for k in fa["/series"]:
                    self.assertTrue(np.array_equal(fa["/series"][k][:], fb["/series"][k][:]), k)


if __name__ == "__main__":
    unittest.main()
