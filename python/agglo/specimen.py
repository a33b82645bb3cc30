"""Agglomerates and specimens through the engine itself (agglo._core): an agglomerate file read
with the engine's reader and checks, and a case's specimen with the bond network its run installs."""
import json
import tempfile
from pathlib import Path

import numpy as np

from .run import _case_file, _in_process, _set_args, core


class Agglomerate:
    """Particles of an agglomerate file or a specimen, one row per sphere (SI units).

    position (n, 3) m, radius (n,) m, velocity (n, 3) m/s, angular_velocity (n, 3) rad/s; mass (n,)
    kg and inertia (n,) kg m^2 where a density was known; description (an HDF5 file's attribute)."""

    def __init__(self, arrays, description=""):
        self.position = arrays["position"]
        self.radius = arrays["radius"]
        self.velocity = arrays["velocity"]
        self.angular_velocity = arrays["angular_velocity"]
        self.mass = arrays.get("mass")
        self.inertia = arrays.get("inertia")
        self.description = description

    def __len__(self):
        return len(self.radius)

    def solid_volume(self):
        """The spheres' volume, m^3."""
        return float(np.sum(4.0 / 3.0 * np.pi * self.radius ** 3))

    def __repr__(self):
        return f"Agglomerate({len(self)} particles)"


class Bonds:
    """The parallel bonds a run installs: particles a < b, rest_length m, tensile_strength and
    cohesion Pa (each bond's own draw where the strengths are distributed)."""

    def __init__(self, arrays):
        self.a = arrays["a"]
        self.b = arrays["b"]
        self.rest_length = arrays["rest_length"]
        self.tensile_strength = arrays["tensile_strength"]
        self.cohesion = arrays["cohesion"]

    def __len__(self):
        return len(self.a)

    def coordination(self, particles):
        """Bonds per particle, (particles,) integers."""
        return np.bincount(self.a, minlength=particles) + np.bincount(self.b, minlength=particles)

    def __repr__(self):
        return f"Bonds({len(self)})"


class Specimen:
    """A case's specimen before its run settles and launches it: particles (Agglomerate), bonds
    (Bonds), report (the summary.json `specimen` object: solid fraction, coordinations, floaters,
    particles lost; empty for a particle file) and from_cache."""

    def __init__(self, d):
        self.particles = Agglomerate(d["particles"])
        self.bonds = Bonds(d["bonds"])
        self.report = json.loads(d["report_json"])
        self.from_cache = bool(d["from_cache"])

    def __repr__(self):
        return f"Specimen({len(self.particles)} particles, {len(self.bonds)} bonds)"


def read_agglomerate(path, density=None):
    """An agglomerate file (.h5 as `agglo pack --out` and the [specimen] cache write it, or a
    particle CSV) read by the engine, with its checks (AggloError for a bad file). With density
    (kg/m^3), mass and inertia too."""
    d = _in_process(core().read_agglomerate, str(path), float(density or 0.0))
    return Agglomerate(d, d["description"])


def specimen(case, sets=None, threads=None):
    """The specimen of a case (a dict or a TOML path) as its run makes it: packed (or reloaded from
    [specimen] cache), with the bonds installed from the case's material and seed."""
    with tempfile.TemporaryDirectory() as tmp:
        path = _case_file(case, tmp)
        return Specimen(_in_process(core().specimen, str(path), _set_args(sets), int(threads or 0)))
