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
from test_cli import AGGLO, COAL, ENV, LAB_CASE  # noqa: E402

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

# what differs between two runs of one case by nature: timings, memory and the command that ran it
VOLATILE = {"wall_clock_seconds", "loop_seconds", "particle_steps_per_second", "phase_seconds", "provenance",
            "render_seconds", "render_wait_seconds", "threads", "peak_rss_bytes"}


def agglo(args, timeout=TIMEOUT, threads=1):
    return subprocess.run([AGGLO, *args], capture_output=True, text=True, env={**ENV, "OMP_NUM_THREADS": str(threads)},
                          timeout=timeout)


# three impacts: the largest fragment of each strikes again, each impact in its own folder
# (at 8 m/s the published coal's 6 mm sphere loses 58 % of its mass in the first impact, and a
# fragment of 32 spheres is left for the third)
SEQUENCE = (CASE.replace("duration = 1.5e-3", "duration = 1.0e-3\nimpacts = 3")
            .replace("velocity = 20.0", "velocity = 8.0").replace("frame_interval = 2e-5", "frame_interval = 5e-5"))


# a uniaxial test of a 5 mm cylinder (~220 spheres, the CLI tests' laboratory case): two seconds
# on one thread, its bonds strong enough that the peak comes after the first progress line (10 %
# of max_strain); a frame every 1e-4 s
LAB = (LAB_CASE.replace("@SHAPE@", "cylinder").replace("@KIND@", "uniaxial").replace('"lab.h5"', '"packed.h5"')
       .replace("frame_interval = 1.0", "frame_interval = 1e-4"))


class Folder:
    def __init__(self, case=CASE):
        self.tmp = tempfile.TemporaryDirectory()
        self.dir = Path(self.tmp.name)
        self.case = self.dir / "case.toml"
        self.case.write_text(case.replace("@COAL@", str(COAL)))

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.tmp.cleanup()


def stop_half_way(folder, out, sig=signal.SIGTERM, extra=(), after=None):
    """Starts a run and sends `sig` once it is stepping: at its first progress line (10 %), or the first
    after a line holding `after`."""
    p = subprocess.Popen([AGGLO, "run", str(folder.case), "--out", str(out), *extra], stdout=subprocess.DEVNULL,
                         stderr=subprocess.PIPE, text=True, env={**ENV, "OMP_NUM_THREADS": "1"})
    lines = []
    waiting = after is not None
    for line in p.stderr:
        lines.append(line)
        if waiting and after in line:
            waiting = False
        if not waiting and " %  t = " in line:
            break
    p.send_signal(sig)
    _, rest = p.communicate(timeout=TIMEOUT)
    return p.returncode, "".join(lines) + rest


class Restart(unittest.TestCase):
    maxDiff = None

    def assert_same_run(self, a, b, summary=True):
        if summary:
            sa = json.loads((a / "summary.json").read_text())
            sb = json.loads((b / "summary.json").read_text())
            self.assertEqual(sa["status"], "completed")
            self.assertEqual({k: v for k, v in sa.items() if k not in VOLATILE},
                             {k: v for k, v in sb.items() if k not in VOLATILE})
        self.assert_same_files(a, b, ("series.h5", "frames", "images", "particles.pvd", "bonds.pvd", "fragments.csv",
                                      "fragments_history.csv", "size_distribution.csv"))

    def stop_and_continue(self, f, whole, assert_same, after=None):
        """Stops a run with SIGTERM (at its first progress line, after a line holding `after`), checks
        the interrupted folder, continues it in place on two threads and, from a copy, into a new
        folder of another name (nothing may depend on the paths); each must be `whole`."""
        stopped = f.dir / "stopped"
        code, err = stop_half_way(f, stopped, after=after)
        self.assertEqual(code, 128 + signal.SIGTERM, err)
        self.assertIn("agglo resume " + str(stopped), err)
        s = json.loads((stopped / "summary.json").read_text())
        self.assertEqual(s["status"], "interrupted")
        self.assertTrue(Path(s["checkpoint"]).is_file())
        copy = f.dir / "copy"
        shutil.copytree(stopped, copy)
        r = agglo(["resume", str(stopped), "-q"], threads=2)
        self.assertEqual(r.returncode, 0, r.stderr)
        assert_same(whole, stopped)
        new = f.dir / "another_folder_name"
        r = agglo(["run", str(f.case), "--out", str(new), "--restart", str(copy), "-q"])
        self.assertEqual(r.returncode, 0, r.stderr)
        assert_same(whole, new)
        for d in (stopped, copy, new):
            shutil.rmtree(d)

    def assert_same_files(self, a, b, names):
        """series.h5 array by array, a folder (frames, images: more than ten) file by file, any
        other file byte for byte."""
        for name in names:
            if name == "series.h5":
                with h5py.File(a / name, "r") as fa, h5py.File(b / name, "r") as fb:
                    self.assertEqual(sorted(fa["/series"]), sorted(fb["/series"]))
                    for k in fa["/series"]:
                        x, y = fa["/series"][k][:], fb["/series"][k][:]
                        self.assertEqual(x.shape, y.shape, k)
                        self.assertTrue(np.array_equal(x, y, equal_nan=True), k)
            elif (a / name).is_dir():
                files = sorted(p.name for p in (a / name).iterdir())
                self.assertEqual(files, sorted(p.name for p in (b / name).iterdir()), name)
                self.assertGreater(len(files), 10)
                differ = [n for n in files if not filecmp.cmp(a / name / n, b / name / n, shallow=False)]
                self.assertEqual(differ, [], name)
            else:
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

            # SIGTERM: a checkpoint, an "interrupted" summary naming it, exit 128 + 15; continued in
            # place on two threads, and into a new folder, which then holds the whole run from t = 0
            self.stop_and_continue(f, whole, self.assert_same_run)

            # a finished run continued to a longer duration is the longer run
            longer = f.dir / "longer"
            r = agglo(["run", str(f.case), "--out", str(longer), "-q", "--set", "impact.duration=1.8e-3"])
            self.assertEqual(r.returncode, 0, r.stderr)
            r = agglo(["resume", str(whole), "-q", "--set", "impact.duration=1.8e-3"])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assert_same_run(longer, whole)

    def assert_same_sequence(self, a, b):
        """Every impact of two repeated-impact runs the same: the case folder (impact 1 and the
        sequence's summary and impacts.csv) and each impacts/impact_N folder."""
        self.assert_same_run(a, b)
        self.assertTrue(filecmp.cmp(a / "impacts.csv", b / "impacts.csv", shallow=False))
        later = sorted(p.name for p in (a / "impacts").iterdir())
        self.assertEqual(later, sorted(p.name for p in (b / "impacts").iterdir()))
        self.assertEqual(later, ["impact_2", "impact_3"])
        for name in later:
            self.assert_same_run(a / "impacts" / name, b / "impacts" / name, summary=False)

    def test_a_stopped_sequence_of_impacts_continues_bit_identical(self):
        with Folder(SEQUENCE) as f:
            r = agglo(["pack", str(f.case)])
            self.assertEqual(r.returncode, 0, r.stderr)
            whole = f.dir / "whole"
            r = agglo(["run", str(f.case), "--out", str(whole), "-q"])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assertEqual(json.loads((whole / "summary.json").read_text())["impacts_done"], 3)
            # each impact leaves its final state as a checkpoint in its own folder
            for d in (whole, whole / "impacts" / "impact_2", whole / "impacts" / "impact_3"):
                self.assertEqual(len(list((d / "checkpoints").glob("checkpoint_*.h5"))), 1, d)

            # stopped in the second impact: impact 1 is replayed from its final checkpoint, impact 2
            # continues from the signal's, impact 3 runs from its relaunch; then stopped in the first
            self.stop_and_continue(f, whole, self.assert_same_sequence, after="impact 2 of 3")
            self.stop_and_continue(f, whole, self.assert_same_sequence)

            # a longer duration: impact 1 runs on, and the impacts after it start from its new end
            longer = f.dir / "longer"
            r = agglo(["run", str(f.case), "--out", str(longer), "-q", "--set", "impact.duration=1.2e-3"])
            self.assertEqual(r.returncode, 0, r.stderr)
            r = agglo(["resume", str(whole), "-q", "--set", "impact.duration=1.2e-3"])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assert_same_sequence(longer, whole)

    def assert_same_lab_test(self, a, b):
        sa = json.loads((a / "summary.json").read_text())
        sb = json.loads((b / "summary.json").read_text())
        self.assertEqual(sa["status"], "completed")
        self.assertEqual({k: v for k, v in sa.items() if k not in VOLATILE},
                         {k: v for k, v in sb.items() if k not in VOLATILE})
        self.assert_same_files(a, b, ("stress_strain.csv", "series.h5", "frames", "particles.pvd", "bonds.pvd"))

    def test_a_stopped_laboratory_test_continues_bit_identical(self):
        with Folder(LAB) as f:
            r = agglo(["pack", str(f.case)])
            self.assertEqual(r.returncode, 0, r.stderr)
            whole = f.dir / "whole"
            r = agglo(["run", str(f.case), "--out", str(whole), "-q"])
            self.assertEqual(r.returncode, 0, r.stderr)
            s = json.loads((whole / "summary.json").read_text())
            self.assertEqual(s["stop_reason"], "post_peak")
            self.assertEqual(len(list((whole / "checkpoints").glob("checkpoint_*.h5"))), 1)
            # stopped before the peak (at the first progress line): the record so far, the loop's
            # counters and how the specimen was made come back from the checkpoint
            self.stop_and_continue(f, whole, self.assert_same_lab_test)
            # a finished test continued: its outputs again, the same
            again = f.dir / "again"
            shutil.copytree(whole, again)
            r = agglo(["resume", str(again), "-q"])
            self.assertEqual(r.returncode, 0, r.stderr)
            self.assert_same_lab_test(whole, again)
            # another test (or an impact) from this checkpoint: another config, refused
            for kind in ("tension", "impact"):
                r = agglo(["run", str(f.case), "--out", str(f.dir / kind), "--restart", str(whole), "--set",
                           f'test.kind="{kind}"'])
                self.assertEqual(r.returncode, 2, r.stderr)
                self.assertIn("another config", r.stderr)
                self.assertFalse((f.dir / kind).exists())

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
            # no checkpoint: a folder without one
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
