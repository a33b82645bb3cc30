#!/usr/bin/python3
"""Fuzzing of agglo's input: mutated shipped cases, materials, particle files and measurements.

Every input must either run (exit 0, with finite physics in summary.json, series.h5 and the last
frames), be refused (exit 2 with an "error:" message on stderr), or blow up with a message (exit
3), within TIMEOUT seconds on one thread: never a signal, a hang, an unexpected error (exit 1) or
another exit code. Some mutations must be refused whatever the implementation (an unknown key, a
NaN, a ragged CSV row, ...): those fail the test when they run; a few must run (a byte-order
mark, CRLF line ends in a case).

The mutations are drawn from the shipped inputs: configs/cases/*.toml and the base cases of
configs/validation (shrunk to tiny specimens: 4 mm packed shapes, 1.2e-4 s impacts, a 201-sphere
lattice ball), configs/materials/*.toml (through [material] file), a particle CSV made by
scripts/make-lattice, and the measurement files of configs/validation/data and ../shared/data
(`agglo validate`, which runs simulations: a file still running after MEASUREMENT_TIMEOUT seconds
was accepted and is killed).

Modes (environment):
  default                 seed 1, one case per mutation kind (91): about 20-35 s on 2 cores
  AGGLO_FUZZ_CASES=N      N cases (the kinds in turn), for a longer run
  AGGLO_FUZZ_SEED=S       the seed (default 1); case I of seed S is always the same input
  AGGLO_FUZZ_ONLY=I,J     only these case indices (to rerun a reproducer)
  AGGLO_FUZZ_JOBS=J       cases at once (default: min(2, cores)); each agglo runs on one thread
  AGGLO_FUZZ_KEEP=DIR     where failed cases' folders are copied (default TMPDIR/agglo-fuzz-failures)
  AGGLO_FUZZ_REPORT=FILE  also write every case's outcome there as JSON
The binary is $AGGLO (default build/app/agglo). On failure the message prints, per case, the
problem, the exact command, the mutated file (or a diff against its base), and stderr's tail.
"""
import concurrent.futures
import difflib
import errno
import json
import math
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
import tomllib
import unittest
from pathlib import Path

import h5py
import numpy as np

ROOT = Path(__file__).resolve().parents[2]
AGGLO = os.environ.get("AGGLO", str(ROOT / "build" / "app" / "agglo"))
MAKE_LATTICE = ROOT / "scripts" / "make-lattice"
SHARED_DATA = ROOT.parent / "shared" / "data"
TIMEOUT = 30.0              # s: a run, or its refusal, on one thread
MEASUREMENT_TIMEOUT = 3.0   # s: a measurement file still being validated after this was accepted
SEED = int(os.environ.get("AGGLO_FUZZ_SEED", "1"))
CASES = int(os.environ["AGGLO_FUZZ_CASES"]) if os.environ.get("AGGLO_FUZZ_CASES") else None
ONLY = [int(i) for i in os.environ.get("AGGLO_FUZZ_ONLY", "").replace(",", " ").split()]
JOBS = int(os.environ.get("AGGLO_FUZZ_JOBS", str(min(2, os.cpu_count() or 1))))
KEEP = Path(os.environ.get("AGGLO_FUZZ_KEEP", Path(tempfile.gettempdir()) / "agglo-fuzz-failures"))
REPORT = os.environ.get("AGGLO_FUZZ_REPORT")

ENV = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
ENV["OMP_NUM_THREADS"] = "1"

COAL_PUBLISHED = ROOT / "configs" / "materials" / "coal_published.toml"
# the tiny impact of tests/e2e/test_cli.py: a 201-sphere FCC ball at 20 m/s for 1.2e-4 s (~1 s)
sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_cli import BASE_CASE  # noqa: E402

PARTICLE_CASE = BASE_CASE.replace("@COAL@", str(COAL_PUBLISHED)).lstrip()
LATTICE_ARGS = ["0.5e-3", "3.2e-3", "ball.csv"]

# ---------------------------------------------------------------------------------------------
# values

NUMBERS = ["0", "-1", "1e308", "-1e308", "5e-324", "nan", "inf", "-inf", "4294967299",
           str(2 ** 63 - 1), "-nan", "+inf", "-0.0", "1e400", "-9223372036854775808",
           "1e-300", "1e300", "1e-12", "1e12", "0.999999", "1", "90", "-90", "360", "0.5"]
OTHERS = ['"text"', "true", "false", "[1.0, 2.0, 3.0]", "[]", '["a", 1]', "{}", "{ a = 1 }",
          "1979-05-27T07:32:00Z", "07:32:00", '""', "0x7fffffff", "0o777", "1_000.5",
          str(2 ** 63), "'literal'", '"\\u00e9t\\u00e9"', '"a\\u0000b"', '"' + "x" * 5000 + '"',
          "0" * 400 + "1", "1e", ".5", "1.", "+", "nan.0", "inf0", '"""multi\nline"""']
INVALID_UTF8 = [b"\xff", b"\xfe\xff", b"\xc0\xaf", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\xc3",
                b"\x80", b"\xe2\x82", b"\xf8\x88\x80\x80\x80"]
BOM = b"\xef\xbb\xbf"

SCALES = [0.0, -1.0, 1e-9, 1e-3, 0.1, 0.5, 0.9, 1.1, 2.0, 10.0, 1e3, 1e9]


# Keys whose value sets the cost of a valid run: scaled only so far that the run stays cheap (or
# so far that [limits] must refuse it), so a timeout means a hang, not a big specimen.
SIZE_KEYS = {"specimen.equivalent_diameter", "specimen.diameter", "specimen.height", "specimen.thickness",
             "limits.particles", "limits.steps", "limits.frames", "output.image_width", "output.image_height",
             "test.max_strain"}
STIFF_KEYS = {"impact.duration", "material.contact.effective_modulus", "material.bond.effective_modulus",
              "material.contact.youngs_modulus"}
FINE_KEYS = {"specimen.radius_min", "specimen.radius_max", "time.safety", "test.strain_rate",
             "material.contact.stiffness_ratio", "material.bond.stiffness_ratio", "output.frame_interval",
             "output.image_interval", "test.strain_interval", "material.density"}


# Plausible numbers that make a valid but long run of these keys (impact.duration = 1: 5e7 steps;
# test.strain_rate = 1: 1e6 steps): not drawn for them.
MODERATE = {"0.5", "1", "0.999999", "90", "-90", "360"}


def pick_value(rng, pool, key):
    values = [v for v in pool if not (v in MODERATE and key in SIZE_KEYS | STIFF_KEYS | FINE_KEYS)]
    return rng.choice(values)


def scaled(value, rng, key=""):
    """A number near or far from a key's value, in TOML (an integer for an integer key)."""
    if isinstance(value, bool):
        return "false" if value else "true"
    factors = SCALES
    if key in SIZE_KEYS:
        factors = [f for f in SCALES if f <= 2]
    elif key in STIFF_KEYS:
        factors = [f for f in SCALES if f <= 10]
    elif key in FINE_KEYS:
        factors = [f for f in SCALES if f <= 1e-9 or f >= (0.5 if key.startswith("specimen.radius") else 0.1)]
    f = rng.choice(factors)
    x = value * f if value != 0 else rng.choice([1.0, 1e-6, 1e6, -1.0, 0.5])
    if isinstance(value, int):
        return str(int(x)) if abs(x) < 2 ** 62 else str(x)
    return repr(float(x))


def value_kind(v):
    """The TOML type of a parsed value: number, string, bool, array, table or datetime."""
    if isinstance(v, bool):
        return "bool"
    if isinstance(v, (int, float)):
        return "number"
    if isinstance(v, str):
        return "string"
    if isinstance(v, list):
        return "array"
    if isinstance(v, dict):
        return "table"
    return "datetime"


def toml_kind(value_text):
    """The TOML type of a value as written: value_kind's, "nan" for a NaN, "bad" when it is not TOML."""
    try:
        v = tomllib.loads("v = " + value_text)["v"]
    except Exception:  # TOMLDecodeError and the parser's own failures alike
        return "bad"
    return "nan" if isinstance(v, float) and math.isnan(v) else value_kind(v)


NUMBER_OR_AUTO = {"time.step", "time.runaway_speed"}  # "auto" or a number


def must_refuse_value(key, value_text, key_types):
    """Why value_text for key must be refused whatever the implementation, or None."""
    vk = toml_kind(value_text)
    if vk == "bad":
        return f"`{value_text[:40]}` is not a TOML value"
    if vk == "nan":
        return f"{key} = nan"
    kk = key_types.get(key)
    if kk is None:
        return None
    if key in NUMBER_OR_AUTO:
        return None if vk in ("number", "string") else f"{key} takes a number or \"auto\", given a {vk}"
    if vk == "datetime" or vk == "table" or (vk != kk):
        return f"{key} is a {kk}, given a {vk}"
    return None


# ---------------------------------------------------------------------------------------------
# a TOML file as lines, with the dotted key of each `key = value` line

LINE_RE = re.compile(r'^(\s*)([A-Za-z0-9_\-]+)(\s*=\s*)("[^"]*"|\[[^\]]*\]|[^\s#]+)(.*)$')
HEADER_RE = re.compile(r'^\s*\[([A-Za-z0-9_.\-]+)\]\s*(#.*)?$')


def key_lines(text, prefix=""):
    """[(line index, dotted key, match)] of the key = value lines; the table headers' indices."""
    table = prefix
    keys, headers = [], []
    for i, line in enumerate(text.split("\n")):
        h = HEADER_RE.match(line)
        if h:
            table = h.group(1)
            headers.append((i, table))
            continue
        m = LINE_RE.match(line)
        if m:
            keys.append((i, f"{table}.{m.group(2)}" if table else m.group(2), m))
    return keys, headers


class Case:
    """One mutated input: the files of its folder, the agglo arguments, what must happen."""

    def __init__(self, index, family, kind, base, what, files, args, must_refuse=None, must_run=None,
                 measurement=False, diff_base=None):
        self.index, self.family, self.kind, self.base, self.what = index, family, kind, base, what
        self.files = files            # name -> bytes
        self.args = args              # list of str or bytes, relative to the case folder
        self.must_refuse = must_refuse  # reason, or None
        self.must_run = must_run        # reason, or None
        self.measurement = measurement
        self.diff_base = diff_base or {}  # name -> bytes of the unmutated file, to print a diff
        self.same_bonds_as = None         # (base name, files): a rigid rotation keeps its bond count


# ---------------------------------------------------------------------------------------------
# the shipped cases, shrunk

def shipped_cases():
    out = sorted((ROOT / "configs" / "cases").glob("*.toml"))
    out += [ROOT / "configs" / "validation" / f"{n}.toml" for n in ("impact", "uniaxial", "brazilian", "tension")]
    return [p for p in out if p.exists()]


def shrink(path):
    """A shipped case made tiny (same keys, smaller numbers), with its paths made absolute."""
    text = path.read_text()
    files = {}

    def abs_path(m):
        rel = m.group(2)
        if rel.endswith(".csv") and "particles" in rel:
            files["ball.csv"] = None  # the lattice ball
            return f'{m.group(1)}"ball.csv"'
        return f'{m.group(1)}"{(path.parent / rel).resolve()}"'

    text = re.sub(r'(?m)^(\s*file\s*=\s*)"([^"]+)"', abs_path, text)
    text = re.sub(r'(?m)^(\s*cache\s*=\s*)"([^"]+)"', r'\1"cache.h5"', text)
    disc = re.search(r'(?m)^\s*shape\s*=\s*"disc"', text) is not None
    for key, value in (("equivalent_diameter", "0.004"), ("diameter", "0.006" if disc else "0.004"),
                       ("height", "0.008"), ("thickness", "0.003"), ("duration", "1.2e-4"),
                       ("strain_rate", "50.0")):
        text = re.sub(rf'(?m)^(\s*{key}\s*=\s*)([^\s#]+)', rf'\g<1>{value}', text)
    return text, files


# ---------------------------------------------------------------------------------------------
# mutations of TOML text

def deep_value(rng, cap=100000):
    depth = rng.choice([d for d in (31, 32, 33, 64, 1000, 100000) if d <= cap] + [cap])
    form = rng.choice(["array", "table", "mixed", "unbalanced"])
    if form == "array":
        v = "[" * depth + "]" * depth
    elif form == "table":
        v = "{ a = " * depth + "1" + " }" * depth
    elif form == "mixed":
        v = "[{ a = " * (depth // 2) + "1" + " }]" * (depth // 2)
    else:
        v = "[" * depth
    return v, f"a {form} nested {depth} deep"


def dotted(rng, cap=50000):
    parts = rng.choice([p for p in (31, 32, 33, 64, 1000, 50000) if p <= cap] + [cap])
    return ".".join(rng.choice(["a", "impact", "x1", '"q"']) for _ in range(parts)), parts


def mutate_toml(rng, text, kind, key_types, prefix=""):
    """(mutated bytes, what, must_refuse, must_run) for one text mutation of a TOML file."""
    lines = text.split("\n")
    keys, headers = key_lines(text, prefix)
    if kind in ("value", "value_other"):
        i, key, m = rng.choice(keys)
        value = pick_value(rng, NUMBERS if kind == "value" else OTHERS, key)
        lines[i] = m.group(1) + m.group(2) + m.group(3) + value + m.group(5)
        return ("\n".join(lines).encode(), f"line {i + 1}: {key} = {value[:60]}",
                must_refuse_value(key, value, key_types), None)
    if kind == "scale":
        numeric = [(i, key, m) for i, key, m in keys if toml_kind(m.group(4)) == "number"]
        i, key, m = rng.choice(numeric)
        value = scaled(tomllib.loads("v = " + m.group(4))["v"], rng, key)
        lines[i] = m.group(1) + m.group(2) + m.group(3) + value + m.group(5)
        return "\n".join(lines).encode(), f"line {i + 1}: {key} = {value} (was {m.group(4)})", None, None
    if kind == "delete":
        i, key, m = rng.choice(keys)
        del lines[i]
        return "\n".join(lines).encode(), f"line {i + 1} ({key}) deleted", None, None
    if kind == "delete_header":
        i, table = rng.choice(headers)
        del lines[i]
        return "\n".join(lines).encode(), f"line {i + 1} ([{table}]) deleted", None, None
    if kind == "duplicate_key":
        i, key, m = rng.choice(keys)
        value = rng.choice([m.group(4), rng.choice(NUMBERS)])
        lines.insert(i + 1, m.group(1) + m.group(2) + " = " + value)
        return ("\n".join(lines).encode(), f"line {i + 1} ({key}) duplicated as `{lines[i + 1].strip()}`",
                f"{key} is defined twice (TOML)", None)
    if kind == "duplicate_table":
        i, table = rng.choice(headers)
        lines.append(f"[{table}]")
        return "\n".join(lines).encode(), f"table [{table}] opened again at the end", f"[{table}] defined twice (TOML)", None
    if kind == "unknown_key":
        name = rng.choice(["bogus", "velocty", "Velocity", "diameter_mm", "seed2", "e"])
        if headers and rng.random() < 0.8:
            i, table = rng.choice(headers)
        else:
            i, table = -1, ""
        value = rng.choice(["1", "0.5", '"x"', "true"])
        lines.insert(i + 1, f"{name} = {value}")
        return ("\n".join(lines).encode(), f"unknown key {table + '.' if table else ''}{name} after line {i + 1}",
                f"unknown key {name}", None)
    if kind == "unknown_table":
        parent = rng.choice(["", "material.", "specimen.", "impact.", "output.", "material.bond."])
        name = parent + rng.choice(["bogus", "extra", "contacts", "Material"])
        where = rng.choice(["end", "start"])
        if where == "end":
            lines.append(f"[{name}]")
        else:
            lines.insert(0, f"[{name}]")
        return "\n".join(lines).encode(), f"empty unknown table [{name}] at the {where}", f"unknown table [{name}]", None
    if kind == "truncate":
        data = text.encode()
        n = rng.randrange(0, len(data))
        return data[:n], f"truncated to its first {n} of {len(data)} bytes", None, None
    if kind == "random_bytes":
        data = bytearray(text.encode())
        for _ in range(rng.randint(1, 8)):
            pos = rng.randrange(0, len(data) + 1)
            data[pos:pos] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 4)))
        return bytes(data), "random bytes inserted (see the file)", None, None
    if kind == "invalid_utf8":
        data = text.encode()
        seq = rng.choice(INVALID_UTF8)
        where = rng.choice(["comment", "string", "key", "anywhere", "value"])
        if where == "comment":
            data = b"# comment " + seq + b"\n" + data
        elif where == "string" and b'"' in data:
            pos = data.index(b'"') + 1
            data = data[:pos] + seq + data[pos:]
        elif where == "key":
            i, key, m = rng.choice(keys)
            line = lines[i].encode()
            cut = len(m.group(1)) + 1
            lines_b = [l.encode() for l in lines]
            lines_b[i] = line[:cut] + seq + line[cut:]
            data = b"\n".join(lines_b)
        elif where == "value":
            i, key, m = rng.choice(keys)
            lines_b = [l.encode() for l in lines]
            lines_b[i] = (m.group(1) + m.group(2) + m.group(3)).encode() + seq + m.group(4).encode()
            data = b"\n".join(lines_b)
        else:
            pos = rng.randrange(0, len(data) + 1)
            data = data[:pos] + seq + data[pos:]
        return data, f"invalid UTF-8 {seq!r} in a {where}", "invalid UTF-8 (TOML files are UTF-8)", None
    if kind == "bom":
        return BOM + text.encode(), "a UTF-8 byte-order mark prepended", None, "a UTF-8 BOM is allowed (docs/config.md)"
    if kind == "crlf":
        return text.replace("\n", "\r\n").encode(), "CRLF line ends", None, "CRLF line ends are TOML"
    if kind == "deep_value":
        value, what = deep_value(rng)
        if keys and rng.random() < 0.5:
            i, key, m = rng.choice(keys)
            lines[i] = m.group(1) + m.group(2) + " = " + value
            what = f"line {i + 1}: {key} = {what}"
        else:
            lines.append("deep = " + value)
            what = f"deep = {what} at the end"
        return "\n".join(lines).encode(), what, "a value that is not the key's type", None
    if kind == "dotted_key":
        key, parts = dotted(rng)
        form = rng.choice(["header", "key", "array_header"])
        if form == "header":
            lines.append(f"[{key}]\nx = 1")
        elif form == "array_header":
            lines.append(f"[[{key}]]")
        else:
            lines.append(f"{key} = 1")
        return "\n".join(lines).encode(), f"a dotted key of {parts} parts as a {form}", f"a key of {parts} parts", None
    if kind == "long_key":
        n = rng.choice([1024, 1025, 4096, 100000])
        lines.append("k" * n + " = 1")
        return "\n".join(lines).encode(), f"a key of {n} characters", "an unknown key", None
    if kind == "axis":  # the one array key: an extra rotation about an axis of extreme components
        axis = [rng.choice(["0.0", "1.0", "-1.0", "1e-200", "1e200", "5e-324", "1e308", "-1e308", "nan", "inf"])
                for _ in range(3)]
        angle = rng.choice(["30.0", "90.0", "-360.0", "1e-300", "0.0"])
        add = f"rotation_axis = [{', '.join(axis)}]\nrotation_angle = {angle}"
        where = [i for i, t in headers if t == "impact"]
        if where:
            lines.insert(where[0] + 1, add)
        else:
            lines.append("[impact]\n" + add)
        refuse = "a rotation axis with a nan or inf component" if any(a in ("nan", "inf") for a in axis) else None
        if all(a == "0.0" for a in axis):
            refuse = "a zero rotation axis"
        return "\n".join(lines).encode(), f"[impact] rotation_axis = [{', '.join(axis)}], rotation_angle = {angle}", refuse, None
    if kind == "array_of_tables":
        i, table = rng.choice(headers)
        lines[i] = f"[[{table}]]"
        return "\n".join(lines).encode(), f"[{table}] made an array of tables [[{table}]]", f"[[{table}]] is not a table", None
    raise ValueError(kind)


# ---------------------------------------------------------------------------------------------
# mutations of a particle CSV

CSV_BAD = ["nan", "NaN", "-nan", "inf", "-inf", "Infinity", "text", "", " ", "1e", "--1", "0.0005abc",
           "0x1p-11", '"0.0005"', "1e400", "\x00", "0,0005"]
CSV_NUMBERS = ["1e308", "-1e308", "-1", "0", "5e-324", "1e-400", "-0", "1e-30", "1", "+0.0005",
               " 0.0005 ", "0.0005 ", "4294967299"]


def read_rows(text):
    lines = text.rstrip("\n").split("\n")
    return lines[0].split(","), [l.split(",") for l in lines[1:]]


def write_rows(header, rows, nl="\n"):
    return (",".join(header) + nl + "".join(",".join(r) + nl for r in rows)).encode()


def mutate_csv(rng, text, kind):
    """(bytes, what, must_refuse, must_run) for one mutation of the lattice ball's CSV."""
    header, rows = read_rows(text)
    col = {c: k for k, c in enumerate(header)}
    r = rng.randrange(len(rows))
    if kind in ("cell_position", "cell_radius", "cell_any"):
        c = {"cell_position": rng.choice(["x", "y", "z"]), "cell_radius": "radius",
             "cell_any": rng.choice(header)}[kind]
        value = rng.choice(CSV_BAD + CSV_NUMBERS)
        rows[r][col[c]] = value
        refuse = None
        if value in CSV_BAD and value != " 0.0005 " and value != "0,0005" and value != '"0.0005"':
            refuse = f"{c} = {value!r} is not a finite number"
        elif value == "0,0005":
            refuse = "a row with an extra field"
        elif c == "radius":
            try:
                f = float(value)
                if not f > 0:
                    refuse = f"radius {value!r} is not positive"
                elif f == 1e308:
                    refuse = "a radius of 1e308 m overlaps every particle"
            except ValueError:
                pass
        elif value in ("1e308", "-1e308"):
            refuse = "a particle 1e308 m away (farther than 1000 m)"
        return write_rows(header, rows), f"row {r + 1}: {c} = {value!r}", refuse, None
    if kind == "row_missing_field":
        del rows[r][rng.randrange(len(rows[r]))]
        return write_rows(header, rows), f"row {r + 1} lacks a field", "a row with fewer fields than the header", None
    if kind == "row_extra_field":
        rows[r].append(rng.choice(["0.0005", "", "x", "nan"]))
        return write_rows(header, rows), f"row {r + 1} has an extra field {rows[r][-1]!r}", None, None
    if kind == "row_blank":
        form = rng.choice(["", ",,,", " ", "#comment"])
        rows.insert(r, [form])
        return (write_rows(header, rows), f"a line {form!r} before row {r + 1}",
                "a row of empty fields" if form == ",,," else None, None)
    if kind == "header_drop":
        c = rng.choice(["x", "y", "z", "radius"])
        k = col[c]
        header.pop(k)
        if rng.random() < 0.5:
            for row in rows:
                row.pop(k)
            what = f"column {c} removed"
        else:
            what = f"header name {c} removed (rows keep 4 fields)"
        return write_rows(header, rows), what, f"no {c} column", None
    if kind == "header_duplicate":
        c = rng.choice(header)
        header.append(c)
        for row in rows:
            row.append(rng.choice(["0", "1e308", "nan", row[col[c]]]))
        return write_rows(header, rows), f"column {c} twice (values in the second vary)", None, None
    if kind == "header_line_twice":
        rows.insert(r, list(header))
        return write_rows(header, rows), f"the header repeated before row {r + 1}", "a row of text", None
    if kind == "header_rename":
        c = rng.choice(header)
        new = rng.choice([c.upper(), " " + c, c + " ", '"' + c + '"', c + "_m", ""])
        header[col[c]] = new
        return write_rows(header, rows), f"header {c!r} renamed {new!r}", None, None
    if kind == "zero_rows":
        form = rng.choice(["header", "header_no_newline", "empty", "newline", "comment"])
        data = {"header": b"x,y,z,radius\n", "header_no_newline": b"x,y,z,radius", "empty": b"",
                "newline": b"\n", "comment": b"# no particles\n"}[form]
        return data, f"zero rows ({form})", "no particles", None
    if kind == "overlap_duplicate":
        rows.insert(r, list(rows[r]))
        return write_rows(header, rows), f"row {r + 1} duplicated (coincident particles)", "coincident particles", None
    if kind == "overlap_near":
        s = (r + 1 + rng.randrange(len(rows) - 1)) % len(rows)
        frac = rng.choice([0.5, 0.9, 0.999, 1e-9])
        x = [float(v) for v in rows[s][:3]]
        rad = float(rows[s][3])
        rows[r][0:3] = [repr(x[0] + frac * 2 * rad), repr(x[1]), repr(x[2])]
        refuse = "overlapping particles" if frac < 0.99 else None
        return (write_rows(header, rows), f"row {r + 1} moved to {frac} x 2R from row {s + 1} (overlap)",
                refuse, None)
    if kind == "csv_bom":
        return BOM + text.encode(), "a UTF-8 byte-order mark prepended", None, None
    if kind == "csv_crlf":
        return write_rows(header, rows, "\r\n"), "CRLF line ends", None, None
    if kind == "csv_utf8":
        seq = rng.choice(INVALID_UTF8)
        if rng.random() < 0.5:
            c = rng.randrange(len(header))
            data = bytearray(write_rows(header, rows))
            line_start = [0] + [k + 1 for k, b in enumerate(data) if b == 0x0A]
            start = line_start[r + 1]
            field_start = start + sum(len(f) + 1 for f in rows[r][:c])
            data[field_start:field_start] = seq
            return (bytes(data), f"invalid UTF-8 {seq!r} before {header[c]} of row {r + 1}",
                    f"{header[c]} is not a number", None)
        data = write_rows(header, rows)
        return data.replace(b"radius", b"radius" + seq, 1), f"invalid UTF-8 {seq!r} after the header's radius", None, None
    if kind == "csv_nul":
        data = bytearray(write_rows(header, rows))
        pos = rng.randrange(len(data))
        data[pos:pos] = b"\x00"
        return bytes(data), f"a NUL byte at offset {pos}", None, None
    if kind == "csv_truncate":
        data = write_rows(header, rows)
        n = rng.randrange(0, len(data))
        return data[:n], f"truncated to its first {n} of {len(data)} bytes", "no particles" if n < 14 else None, None
    if kind == "csv_random_bytes":
        data = bytearray(write_rows(header, rows))
        for _ in range(rng.randint(1, 8)):
            pos = rng.randrange(len(data) + 1)
            data[pos:pos] = bytes(rng.randrange(256) for _ in range(rng.randint(1, 4)))
        return bytes(data), "random bytes inserted (see the diff)", None, None
    if kind == "velocity_columns":
        extra = ["vx", "vy", "vz", "wx", "wy", "wz"]
        header += extra
        target = rng.randrange(len(extra))
        value = rng.choice(["nan", "inf", "1e308", "-1e308", "1e5", "-300", "5e-324", "", "x", "1e9"])
        for k, row in enumerate(rows):
            row += ["0"] * len(extra)
            if k == r or rng.random() < 0.05:
                row[4 + target] = value
        refuse = f"{extra[target]} = {value!r}" if value in ("nan", "inf", "", "x") else None
        return write_rows(header, rows), f"columns {','.join(extra)}, {extra[target]} = {value!r} in row {r + 1} and a few others", refuse, None
    if kind == "sparse":
        form = rng.choice(["one", "two_apart", "scaled", "far_floater", "tiny_and_huge"])
        if form == "one":
            rows = [rows[r]]
        elif form == "two_apart":
            rows = [["0", "0", "0", "0.0005"], ["0.01", "0", "0", "0.0005"]]
        elif form == "scaled":
            rows = [[repr(float(v) * 10) for v in row[:3]] + [row[3]] for row in rows]
        elif form == "far_floater":
            rows.append([rng.choice(["999", "-999", "1000", "1001", "0.5"]), "0", "0", "0.0005"])
        else:
            rows.append(["0.05", "0", "0", "2e-5"])
            rows.append(["-0.05", "0", "0", "0.02"])
        refuse = "a particle farther than 1000 m" if form == "far_floater" and rows[-1][0] == "1001" else None
        return write_rows(header, rows), f"sparse specimen: {form}", refuse, None
    if kind == "csv_scale":
        form = rng.choice(["radius", "positions", "jitter", "velocity"])
        if form == "radius":
            # not 1e-3: a valid run of ~1.4e6 steps (tens of seconds); 1e-9 is one [limits] must refuse
            f = rng.choice([0.5, 0.9, 0.999, 1.001, 1.1, 1e-9, 1e3])
            for row in rows:
                row[3] = repr(float(row[3]) * f)
            what, refuse = f"every radius x {f}", ("overlapping particles" if f > 1.05 else None)
        elif form == "positions":
            f = rng.choice([1.001, 1.1, 2.0, 1e3, 1e-3, -1.0, 0.0])
            for row in rows:
                row[0:3] = [repr(float(v) * f) for v in row[0:3]]
            what, refuse = f"every position x {f}", ("overlapping particles" if abs(f) < 0.9 else None)
        elif form == "jitter":
            e = rng.choice([1e-6, 1e-4, 1e-3])
            for row in rows:
                row[0:3] = [repr(float(v) + rng.uniform(-e, e) * 5e-4) for v in row[0:3]]
            what, refuse = f"positions jittered by {e} of the radius", None
        else:
            header += ["vx", "vy", "vz", "wx", "wy", "wz"]
            vmax = rng.choice([1.0, 100.0, 1e4, 1e6])
            for row in rows:
                row += [repr(rng.uniform(-vmax, vmax)) for _ in range(6)]
            what, refuse = f"random velocities and spins up to {vmax:g} m/s, rad/s", None
        return write_rows(header, rows), what, refuse, None
    if kind == "long_cell":
        digits = rng.choice([400, 5000, 100000])
        value = "0." + "0" * digits + "5" if rng.random() < 0.5 else "5" + "0" * digits
        rows[r][col["radius"]] = value
        return write_rows(header, rows), f"row {r + 1}: radius of {digits} digits", None, None
    raise ValueError(kind)


# ---------------------------------------------------------------------------------------------
# mutations of a measurement CSV

QUANTITIES = ("ucs", "youngs_modulus", "poisson_ratio", "tensile_strength", "damage_ratio", "mass_fraction_broken",
              "fragment_count", "largest_fragment_fraction", "max_wall_force", "broken")


def measurement_files():
    files = sorted((ROOT / "configs" / "validation" / "data").glob("*.csv"))
    files += sorted(SHARED_DATA.glob("*.csv")) if SHARED_DATA.is_dir() else []
    return files


def mutate_measurement(rng, text, kind):
    lines = text.split("\n")
    first = next(k for k, l in enumerate(lines) if l.strip() and not l.startswith("#"))
    header = lines[first].split(",")
    data = [k for k in range(first + 1, len(lines)) if lines[k].strip() and not lines[k].startswith("#")]
    r = rng.choice(data)
    if kind == "m_cell":
        fields = lines[r].split(",")
        c = rng.randrange(len(fields))
        value = rng.choice(["nan", "inf", "-1", "0", "1e308", "-1e308", "5e-324", "text", "", "1e400", '"x'])
        fields[c] = value
        lines[r] = ",".join(fields)
        name = header[c]
        quantity = name in QUANTITIES
        numeric = quantity or name in ("size", "strain_rate", "velocity", "repeat")
        refuse = None
        if numeric and value in ("nan", "inf", "text", "1e400", '"x'):
            refuse = f"{name} = {value!r} is not a finite number"
        elif (quantity or name in ("size", "strain_rate", "velocity")) and value in ("-1", "-1e308"):
            refuse = f"{name} = {value} is negative"
        elif name in ("size", "strain_rate", "velocity") and value in ("0", "5e-324"):
            refuse = f"{name} = {value} is not positive" if value == "0" else None
        if value == '"x':
            refuse = "an unterminated quote"
        if name == "test" and value != "":
            refuse = f"test = {value!r}"
        what = f"line {r + 1}: {header[c]} = {value!r}" + (" (a quantity)" if quantity else "")
        return "\n".join(lines).encode(), what, refuse, None
    if kind == "m_header_unknown":
        lines[first] += ",bogus"
        for k in data:
            lines[k] += ",1"
        return "\n".join(lines).encode(), "an unknown column bogus", "an unknown column", None
    if kind == "m_header_duplicate":
        c = rng.randrange(len(header))
        lines[first] += "," + header[c]
        for k in data:
            lines[k] += "," + lines[k].split(",")[c]
        return "\n".join(lines).encode(), f"column {header[c]} twice", "a repeated column", None
    if kind == "m_drop_test":
        if "test" not in header:
            return "\n".join(lines).encode(), "unchanged (no test column)", None, None
        c = header.index("test")
        for k in [first] + data:
            f = lines[k].split(",")
            del f[c]
            lines[k] = ",".join(f)
        return "\n".join(lines).encode(), "the test column removed", "no test column", None
    if kind == "m_ragged":
        f = lines[r].split(",")
        if rng.random() < 0.5:
            f.pop()
        else:
            f.append("1")
        lines[r] = ",".join(f)
        return "\n".join(lines).encode(), f"line {r + 1} with {len(f)} fields", "a row with a different number of fields", None
    if kind == "m_bom_crlf":
        form = rng.choice(["bom", "crlf", "both"])
        t = text.replace("\n", "\r\n") if form != "bom" else text
        return (BOM if form != "crlf" else b"") + t.encode(), f"{form}", None, None
    if kind == "m_utf8":
        seq = rng.choice(INVALID_UTF8)
        b = [l.encode() for l in lines]
        b[r] = seq + b[r]
        return b"\n".join(b), f"invalid UTF-8 {seq!r} at the start of line {r + 1}", f"line {r + 1} is not UTF-8", None
    if kind == "m_truncate":
        d = text.encode()
        n = rng.randrange(0, len(d))
        return d[:n], f"truncated to its first {n} of {len(d)} bytes", None, None
    if kind == "m_quote":
        lines[r] = lines[r] + ',"unterminated'
        return "\n".join(lines).encode(), f"an unterminated quote on line {r + 1}", "an unterminated quote", None
    if kind == "m_empty":
        form = rng.choice(["empty", "comments", "header"])
        d = {"empty": b"", "comments": b"# nothing\n# at all\n", "header": lines[first].encode() + b"\n"}[form]
        return d, f"no rows ({form})", "no measurement", None
    raise ValueError(kind)


# ---------------------------------------------------------------------------------------------
# the plan: every kind in turn (shuffled by the seed); case i of a seed is always the same

CONFIG_KINDS = ["scale", "scale", "scale", "value", "value", "value_other", "delete", "delete_header", "duplicate_key", "duplicate_table",
                "unknown_key", "unknown_table", "truncate", "random_bytes", "invalid_utf8", "bom", "crlf",
                "deep_value", "dotted_key", "long_key", "array_of_tables", "value", "value_other", "axis"]
MATERIAL_KINDS = ["scale", "scale", "value", "value_other", "delete", "duplicate_key", "unknown_key", "truncate", "invalid_utf8"]
SET_KINDS = ["set_scale", "set_scale", "set_scale", "set_value", "set_value", "set_other", "set_unknown", "set_malformed", "set_dotted", "set_deep",
             "set_bytes"]
CSV_KINDS = ["csv_scale", "csv_scale", "cell_position", "cell_radius", "cell_any", "row_missing_field", "row_extra_field", "row_blank",
             "header_drop", "header_duplicate", "header_line_twice", "header_rename", "zero_rows",
             "overlap_duplicate", "overlap_near", "csv_bom", "csv_crlf", "csv_utf8", "csv_nul", "csv_truncate",
             "csv_random_bytes", "velocity_columns", "sparse", "long_cell", "cell_radius", "cell_position"]
# each value the contract names, once per round, on a random float key through --set
LISTED = ["0", "-1", "1e308", "-1e308", "5e-324", "nan", "inf", "4294967299", str(2 ** 63 - 1), '"text"', "true",
          "[1.0, 2.0]"]
MEASUREMENT_KINDS = ["m_cell", "m_header_unknown", "m_header_duplicate", "m_drop_test", "m_ragged", "m_bom_crlf",
                     "m_utf8", "m_truncate", "m_quote", "m_empty"]


def schedule(seed):
    plan = ([("config", k) for k in CONFIG_KINDS] + [("material", k) for k in MATERIAL_KINDS]
            + [("set", k) for k in SET_KINDS] + [("set", "listed:" + v) for v in LISTED]
            + [("csv", k) for k in CSV_KINDS]
            + [("measurement", k) for k in MEASUREMENT_KINDS])
    random.Random(f"plan/{seed}").shuffle(plan)
    return plan


class Inputs:
    """What the mutations start from: the lattice ball, the shrunk cases, the key types."""

    def __init__(self, work):
        self.ball = (work / "ball.csv")
        subprocess.run([sys.executable, str(MAKE_LATTICE), *LATTICE_ARGS[:2], str(self.ball)], check=True,
                       capture_output=True)
        self.ball_text = self.ball.read_text()
        self.cases = {p.relative_to(ROOT).as_posix(): shrink(p) for p in shipped_cases()}
        self.materials = {p.relative_to(ROOT).as_posix(): p.read_text()
                          for p in sorted((ROOT / "configs" / "materials").glob("*.toml"))}
        self.measurements = {(p.relative_to(ROOT).as_posix() if p.is_relative_to(ROOT) else f"../shared/data/{p.name}"):
                             p.read_text() for p in measurement_files()}
        self.key_types = {}
        self.key_values = {}

    def learn_keys(self, resolved_text):
        def walk(d, prefix):
            for k, v in d.items():
                name = f"{prefix}.{k}" if prefix else k
                if isinstance(v, dict):
                    walk(v, name)
                else:
                    self.key_types[name] = value_kind(v)
                    self.key_values[name] = v
        walk(tomllib.loads(resolved_text), "")
        self.key_types.pop("output.dir", None)
        # path keys that case.resolved.toml does not list
        self.key_types.update({"material.file": "string", "specimen.cache": "string"})


def make_case(inputs, seed, index):
    plan = schedule(seed)
    family, kind = plan[index % len(plan)]
    rng = random.Random(f"{seed}/{index}")
    ball = inputs.ball_text.encode()
    run_args = ["run", "case.toml", "--out", "out"]
    if family == "config":
        base = rng.choice(sorted(inputs.cases))
        text, extra = inputs.cases[base]
        data, what, refuse, must_run = mutate_toml(rng, text, kind, inputs.key_types)
        files = {"case.toml": data}
        if "ball.csv" in extra:
            files["ball.csv"] = ball
        case = Case(index, family, kind, base, what, files, run_args, refuse, must_run,
                    diff_base={"case.toml": text.encode()})
        if kind == "axis":
            case.same_bonds_as = (base, {**files, "case.toml": text.encode()})
        return case
    if family == "material":
        base = rng.choice(sorted(inputs.materials))
        text = inputs.materials[base]
        data, what, refuse, must_run = mutate_toml(rng, text, kind, inputs.key_types)
        # a shorter impact: flat-jointed bonds cost ten times as much per step (~10 s for 1.2e-4 s)
        case = PARTICLE_CASE.replace(f'"{COAL_PUBLISHED}"', '"material.toml"').replace("1.2e-4", "4e-5")
        return Case(index, family, kind, base, what, {"case.toml": case.encode(), "material.toml": data,
                                                        "ball.csv": ball}, run_args, refuse, must_run,
                    diff_base={"material.toml": text.encode()})
    if family == "set":
        files = {"case.toml": PARTICLE_CASE.encode(), "ball.csv": ball}
        keys = sorted(inputs.key_types)
        refuse = None
        base = "PARTICLE_CASE (tests/e2e/test_fuzz.py)"
        if kind == "set_scale":
            if rng.random() < 0.5:
                base = rng.choice(sorted(inputs.cases))
                text, extra = inputs.cases[base]
                files = {"case.toml": text.encode()}
                if "ball.csv" in extra:
                    files["ball.csv"] = ball
            numeric = [k for k in keys if inputs.key_types[k] in ("number", "bool")]
            sets = [f"{k}={scaled(inputs.key_values[k], rng, k)}" for k in rng.sample(numeric, rng.randint(1, 3))]
        elif kind.startswith("listed:"):
            value = kind.split(":", 1)[1]
            key = rng.choice([k for k in keys if isinstance(inputs.key_values.get(k), float)])
            refuse = must_refuse_value(key, value, inputs.key_types)
            sets = [f"{key}={value}"]
        elif kind in ("set_value", "set_other"):
            key = rng.choice(keys)
            value = pick_value(rng, NUMBERS if kind == "set_value" else OTHERS, key)
            refuse = must_refuse_value(key, value, inputs.key_types)
            if refuse and toml_kind(value) == "bad":
                refuse = None  # a bare word is taken as a string: not always wrong
                if inputs.key_types.get(key) == "number" and key not in NUMBER_OR_AUTO:
                    refuse = f"{key} is a number, given `{value[:40]}`"
            sets = [f"{key}={value}"]
        elif kind == "set_unknown":
            sets = [rng.choice(["impact.bogus=1", "bogus=1", "material.bond.bogus=2", "impact.velocity.x=1",
                                "impact=1", "material={}", "output.dir.x=1", "limits.bogus=1"])]
            refuse = "an unknown or misplaced key"
        elif kind == "set_malformed":
            sets = [rng.choice(["impact.velocity=", "impact.velocity", "=5", "impact.velocity==5",
                                "impact.velocity=5 6", ".velocity=5", "impact..velocity=5", "impact.velocity.=5",
                                " impact.velocity=5", "impact.velocity=\"5", "impact.velocity=[5",
                                "impact.velocity=5,", "impact.vélocité=5", "\"impact\".velocity=5",
                                "impact.velocity=5 # comment", "impact.velocity=0x14"])]
            ok = {"impact.velocity=0x14", "impact.velocity=5 # comment", "\"impact\".velocity=5",
                  " impact.velocity=5", "impact.velocity=5 6", "impact.velocity=\"5"}
            refuse = None if sets[0] in ok else f"a malformed --set {sets[0]!r}"
        elif kind == "set_dotted":
            key, parts = dotted(rng, 20000)  # an argument is at most 128 KiB
            sets = [f"{key}=1"]
            refuse = f"a key of {parts} parts"
        elif kind == "set_deep":
            value, what = deep_value(rng, 10000)  # an argument is at most 128 KiB (MAX_ARG_STRLEN)
            sets = [f"{rng.choice(keys)}={value}"]
            refuse = "a value that is not the key's type"
        else:  # set_bytes
            seq = rng.choice(INVALID_UTF8)
            sets = [rng.choice([b"impact.velocity=" + seq, b"impact." + seq + b"=1", b"specimen.shape=" + seq,
                                b"specimen.file=" + seq + b".csv", b"output.colouring=\"" + seq + b"\""])]
            refuse = "invalid UTF-8"
        args = list(run_args)
        for s in sets:
            args += ["--set", s]
        what = "--set " + " ".join(repr(s) if isinstance(s, bytes) else s for s in sets)
        if len(what) > 200:
            what = what[:200] + f"... ({len(what)} characters)"
        return Case(index, family, kind, base, what, files, args, refuse, None)
    if family == "csv":
        data, what, refuse, must_run = mutate_csv(rng, inputs.ball_text, kind)
        return Case(index, family, kind, "ball.csv (scripts/make-lattice " + " ".join(LATTICE_ARGS) + ")", what,
                    {"case.toml": PARTICLE_CASE.encode(), "ball.csv": data}, run_args, refuse, must_run,
                    diff_base={"ball.csv": ball})
    base = rng.choice(sorted(inputs.measurements))
    text = inputs.measurements[base]
    data, what, refuse, must_run = mutate_measurement(rng, text, kind)
    if "shared/data" in base and refuse is None:
        refuse = None  # the shared files are not in the measurement format: refused anyway, not a must here
    args = ["validate", "data.csv", "--out", "out", "--bases", str(ROOT / "configs" / "validation"),
            "--seeds", "1", "--parallel", "1"]
    return Case(index, family, kind, base, what, {"data.csv": data}, args, refuse, must_run, measurement=True,
                diff_base={"data.csv": text.encode()})


# ---------------------------------------------------------------------------------------------
# running one case and checking what it left

VTK_LOCK = threading.Lock()


def nonfinite_in_json(value, path="$"):
    if isinstance(value, float) and not math.isfinite(value):
        return [path]
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in nonfinite_in_json(v, f"{path}.{k}")]
    if isinstance(value, list):
        return [p for k, v in enumerate(value) for p in nonfinite_in_json(v, f"{path}[{k}]")]
    return []


def strict_json(path):
    def constant(c):
        raise ValueError(f"{c} is not JSON")
    return json.loads(path.read_bytes().decode("utf-8"), parse_constant=constant)


def check_outputs(out):
    """Problems with a completed run's output folder (empty when its physics are all finite)."""
    problems = []
    try:
        summary = strict_json(out / "summary.json")
        bad = nonfinite_in_json(summary)
        if bad:
            problems.append(f"summary.json: non-finite {', '.join(bad[:6])}")
        if summary.get("status") != "completed":
            problems.append(f"summary.json: status {summary.get('status')!r} after exit 0")
    except Exception as e:  # noqa: BLE001
        problems.append(f"summary.json: {type(e).__name__}: {e}")
    try:
        with h5py.File(out / "series.h5", "r") as f:
            bad = []

            def visit(name, obj):
                if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fiu":
                    a = np.asarray(obj[()])
                    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                        k = int(np.argmax(~np.isfinite(a.ravel())))
                        bad.append(f"{name} (first at row {k}: {a.ravel()[k]})")
            f.visititems(visit)
            if bad:
                problems.append(f"series.h5: non-finite {', '.join(bad[:6])}")
    except Exception as e:  # noqa: BLE001
        problems.append(f"series.h5: {type(e).__name__}: {e}")
    for kind in ("particles", "bonds"):
        frames = sorted((out / "frames").glob(f"{kind}_*.vtu"))
        if not frames:
            if kind == "particles":
                problems.append("no frames/particles_*.vtu")
            continue
        bad = vtu_nonfinite(frames[-1])
        if bad:
            problems.append(f"{frames[-1].relative_to(out)}: {bad}")
    return problems


def vtu_nonfinite(path):
    with VTK_LOCK:
        from vtkmodules.util.numpy_support import vtk_to_numpy
        from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader
        reader = vtkXMLUnstructuredGridReader()
        reader.SetFileName(str(path))
        reader.Update()
        grid = reader.GetOutput()
        if grid is None or (grid.GetNumberOfPoints() == 0 and "particles" in path.name):
            return "unreadable or empty"
        bad = []
        arrays = []
        if grid.GetPoints() is not None:
            arrays.append(("Points", vtk_to_numpy(grid.GetPoints().GetData())))
        for data in (grid.GetPointData(), grid.GetCellData()):
            for k in range(data.GetNumberOfArrays()):
                if data.GetArray(k) is not None:
                    arrays.append((data.GetArrayName(k), vtk_to_numpy(data.GetArray(k))))
        for name, a in arrays:
            if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
                bad.append(name)
        return ", ".join(f"non-finite {n}" for n in bad)


def run_agglo(args, cwd, timeout):
    """(returncode or None on timeout, stderr text, seconds)."""
    for attempt in range(13):  # the binary may be relinked under a running fuzz: wait for it
        try:
            start = time.monotonic()
            p = subprocess.Popen([AGGLO, *args], cwd=cwd, env=ENV, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, start_new_session=True)
            break
        except OSError as e:  # missing, or "text file busy" while being written
            if e.errno not in (errno.ENOENT, errno.ETXTBSY, errno.EACCES) or attempt == 12:
                raise
            time.sleep(10)
    try:
        _, err = p.communicate(timeout=timeout)
        rc = p.returncode
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        _, err = p.communicate()
        rc = None
    # the process group (a validate's child runs) goes with it
    try:
        os.killpg(p.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass
    return rc, err.decode("utf-8", errors="replace"), time.monotonic() - start


BASE_BONDS = {}
BASE_LOCK = threading.Lock()


def rotation_kept_bonds(case, out):
    """An extra rotation is rigid: the specimen it turns has the unrotated one's bonds."""
    name, files = case.same_bonds_as
    with BASE_LOCK:
        if name not in BASE_BONDS:
            d = out.parent.parent / f"unrotated{len(BASE_BONDS)}"
            d.mkdir()
            for n, data in files.items():
                (d / n).write_bytes(data)
            rc, _, _ = run_agglo(["run", "case.toml", "--out", "out"], d, TIMEOUT)
            BASE_BONDS[name] = strict_json(d / "out" / "summary.json").get("bonds_initial") if rc == 0 else None
            shutil.rmtree(d, ignore_errors=True)
        expected = BASE_BONDS[name]
    got = strict_json(out / "summary.json").get("bonds_initial")
    if expected is None or got is None or abs(got - expected) <= max(2, 0.01 * expected):
        return []
    return [f"{got} bonds after the rotation, {expected} unrotated (not a rigid rotation)"]


def judge(case, rc, stderr, out):
    """(outcome, problem or None)."""
    if rc is None:
        if case.measurement:
            if case.must_refuse:
                return "timeout", f"still running after {MEASUREMENT_TIMEOUT:g} s: not refused though {case.must_refuse}"
            return "runs", None
        return "timeout", f"no result within {TIMEOUT:g} s (a hang, or a run far too long for its input)"
    if rc < 0:
        return "signal", f"killed by signal {-rc} ({signal.Signals(-rc).name if -rc in signal.valid_signals() else '?'})"
    has_message = any("error:" in line and len(line.split("error:", 1)[1].strip()) > 3 for line in stderr.splitlines())
    if rc == 0:
        if case.must_refuse:
            return "accepted", f"exit 0, but the input must be refused: {case.must_refuse}"
        if case.measurement:
            return "ran", None
        problems = check_outputs(out)
        if case.same_bonds_as and not problems:
            problems += rotation_kept_bonds(case, out)
        return ("ran", None) if not problems else ("bad_output", "exit 0 with " + "; ".join(problems))
    if rc == 2 or rc == 3:
        outcome = "refused" if rc == 2 else "blew_up"
        if not has_message:
            return outcome, f"exit {rc} without an 'error: ...' message on stderr"
        if case.must_run:
            return outcome, f"exit {rc}, but the input must run: {case.must_run}"
        if (out / "summary.json").exists():
            try:
                strict_json(out / "summary.json")
            except Exception as e:  # noqa: BLE001
                return outcome, f"exit {rc} leaving an invalid summary.json: {type(e).__name__}: {e}"
        return outcome, None
    if rc == 1:
        return "unexpected", "exit 1 (unexpected error)"
    return "exit", f"exit {rc}"


def show(name, data, base=None):
    """A file for the report: its text, or a diff against its base, capped."""
    if base is not None and data != base and len(data) < 2_000_000:
        a = base.decode("utf-8", errors="backslashreplace").splitlines(keepends=True)
        b = data.decode("utf-8", errors="backslashreplace").splitlines(keepends=True)
        diff = "".join(difflib.unified_diff(a, b, f"{name} (base)", name, n=1))
        changed = sum(1 for l in diff.splitlines() if l[:1] in "+-") - 2
        if changed > 40:  # a whole-file change (scaled columns, CRLF): its head, the rest is in the kept folder
            head = "".join(b[:12])
            return f"--- {name}: {changed} lines differ from its base; its first lines ---\n{head}...\n"
        if len(data) > 2500 or len(diff) < len(data):
            body = diff if len(diff) < 4000 else diff[:3000] + f"\n... ({len(diff)} characters of diff)\n"
            return f"--- {name}: diff against its base ---\n{body}"
    try:
        text = data.decode("utf-8")
        body = text if len(text) < 4000 else text[:2500] + f"\n... ({len(text)} characters) ...\n" + text[-500:]
    except UnicodeDecodeError:
        body = repr(data) if len(data) < 3000 else repr(data[:2000]) + f" ... ({len(data)} bytes) ... " + repr(data[-300:])
    return f"--- {name} ---\n{body}"


def command_line(case):
    def q(a):
        if isinstance(a, bytes):
            return "$'" + "".join(chr(b) if 32 <= b < 127 and b not in (39, 92) else f"\\x{b:02x}" for b in a) + "'"
        return a if re.fullmatch(r"[A-Za-z0-9_./=:,+-]+", a) else "'" + a.replace("'", "'\\''") + "'"
    line = "OMP_NUM_THREADS=1 agglo " + " ".join(q(a) for a in case.args)
    return line if len(line) < 600 else line[:500] + f"... ({len(line)} characters)"


def run_case(case, work):
    d = work / f"case{case.index:04d}"
    d.mkdir()
    for name, data in case.files.items():
        (d / name).write_bytes(data)
    timeout = MEASUREMENT_TIMEOUT if case.measurement else TIMEOUT
    rc, stderr, seconds = run_agglo(case.args, d, timeout)
    outcome, problem = judge(case, rc, stderr, d / "out")
    result = {"index": case.index, "family": case.family, "kind": case.kind, "base": case.base, "what": case.what,
              "rc": rc, "outcome": outcome, "problem": problem, "seconds": round(seconds, 3),
              "stderr_tail": stderr[-1500:]}
    if problem:
        keep = KEEP / f"seed{SEED}_case{case.index:04d}"
        shutil.rmtree(keep, ignore_errors=True)
        shutil.copytree(d, keep, ignore=shutil.ignore_patterns("out"))
        result["kept"] = str(keep)
        result["command"] = command_line(case)
        result["report"] = "\n".join([
            f"[case {case.index}] {case.family}/{case.kind} of {case.base}: {case.what}",
            f"  problem: {problem}",
            f"  rerun: AGGLO_FUZZ_SEED={SEED} AGGLO_FUZZ_ONLY={case.index} /usr/bin/python3 tests/e2e/test_fuzz.py",
            f"  files kept in {keep}; there: {command_line(case)}",
            *[show(n, data, case.diff_base.get(n)) for n, data in case.files.items()
              if n in case.diff_base or n == "case.toml"],
            *(["--- ball.csv: unmutated, made by /usr/bin/python3 scripts/make-lattice " + " ".join(LATTICE_ARGS)]
              if "ball.csv" in case.files and "ball.csv" not in case.diff_base else []),
            "--- stderr (tail) ---", stderr[-1500:].rstrip() or "(empty)", ""])
    shutil.rmtree(d, ignore_errors=True)
    return result


class Fuzz(unittest.TestCase):
    def test_mutated_inputs_run_or_are_refused(self):
        started = time.monotonic()
        with tempfile.TemporaryDirectory(prefix="agglo-fuzz-") as tmp:
            work = Path(tmp)
            inputs = Inputs(work)
            # the unmutated tiny case runs, and tells the keys and their types
            base = work / "base"
            base.mkdir()
            shutil.copy(inputs.ball, base / "ball.csv")
            (base / "case.toml").write_text(PARTICLE_CASE)
            rc, err, _ = run_agglo(["run", "case.toml", "--out", "out"], base, TIMEOUT)
            self.assertEqual(rc, 0, f"the unmutated tiny case fails: {err}")
            self.assertEqual(check_outputs(base / "out"), [])
            inputs.learn_keys((base / "out" / "case.resolved.toml").read_text())

            n = CASES if CASES is not None else len(schedule(SEED))
            indices = ONLY or list(range(n))
            cases = [make_case(inputs, SEED, i) for i in indices]
            def one(case):
                try:
                    return run_case(case, work)
                except Exception as e:  # noqa: BLE001  (a harness error fails this case, not the run)
                    return {"index": case.index, "family": case.family, "kind": case.kind, "base": case.base,
                            "what": case.what, "rc": None, "outcome": "harness_error", "problem": repr(e),
                            "report": f"[case {case.index}] {case.family}/{case.kind} of {case.base}: "
                                      f"{case.what}\n  harness error: {e!r}\n"}
            with concurrent.futures.ThreadPoolExecutor(max_workers=JOBS) as pool:
                results = list(pool.map(one, cases))
        seconds = time.monotonic() - started
        counts = {}
        for r in results:
            counts[r["outcome"]] = counts.get(r["outcome"], 0) + 1
        failures = [r for r in results if r["problem"]]
        print(f"\nfuzz: seed {SEED}, {len(results)} cases in {seconds:.1f} s ({JOBS} at once): "
              + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + f"; {len(failures)} failed",
              file=sys.stderr)
        if REPORT:
            Path(REPORT).write_text(json.dumps({"seed": SEED, "seconds": seconds, "counts": counts,
                                                "results": results}, indent=1))
        if failures:
            self.fail(f"{len(failures)} of {len(results)} fuzzed inputs broke the contract (seed {SEED}):\n\n"
                      + "\n".join(r["report"] for r in failures))


if __name__ == "__main__":
    unittest.main()
