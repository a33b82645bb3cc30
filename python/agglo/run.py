"""Running a case: through the agglo executable, or in process through the compiled agglo._core."""
import json
import math
import os
import subprocess
import tempfile
from pathlib import Path

_ROOT = Path(__file__).resolve().parents[2]


class AggloError(RuntimeError):
    """agglo refused the case or failed: `code` is its exit code, `stderr` what it said."""

    def __init__(self, code, stderr):
        lines = [l for l in stderr.splitlines() if "error" in l] or stderr.splitlines()[-1:] or [""]
        super().__init__(f"agglo exited {code}: {lines[0]}")
        self.code = code
        self.stderr = stderr


def agglo_executable():
    """$AGGLO, else this checkout's build/app/agglo."""
    exe = os.environ.get("AGGLO", str(_ROOT / "build" / "app" / "agglo"))
    if not Path(exe).exists():
        raise FileNotFoundError(f"no agglo executable at {exe}: build it (scripts/build) or set AGGLO")
    return exe


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, (str, Path)):
        return json.dumps(str(v))  # a TOML basic string is a JSON string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as a TOML value")


def to_toml(config, prefix=""):
    """A nested dict of numbers, strings, booleans and lists as TOML text (tables for dicts)."""
    lines, tables = [], []
    for k, v in config.items():
        if isinstance(v, dict):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    out = ""
    if lines:
        out += (f"[{prefix}]\n" if prefix else "") + "\n".join(lines) + "\n"
    for k, v in tables:
        name = f"{prefix}.{k}" if prefix else k
        sub = to_toml(v, name)
        out += ("\n" if out else "") + (sub if sub else f"[{name}]\n")
    return out


def core():
    """The compiled module agglo._core (built by scripts/build where pybind11 is installed)."""
    try:
        from . import _core
    except ImportError as e:
        raise ImportError("agglo._core is not built: install pybind11-dev (scripts/install-deps) and run "
                          f"scripts/build ({e})") from e
    return _core


def core_available():
    """Whether agglo._core (the engine in process) is built in this checkout."""
    try:
        core()
        return True
    except ImportError:
        return False


def _set_args(sets):
    """{"impact.velocity": 5} or ["impact.velocity=5"] as KEY=VALUE strings."""
    return [s if isinstance(s, str) else f"{s[0]}={_toml_value(s[1])}"
            for s in (sets.items() if isinstance(sets, dict) else (sets or []))]


def _case_file(case, tmp, has_out=True):
    """The TOML file of a case given as a dict (written into tmp) or as a path."""
    if isinstance(case, dict):
        if not has_out:
            raise ValueError("run(dict): give out= (the output folder)")
        path = Path(tmp) / "case.toml"
        path.write_text(to_toml(_absolute_paths(case)))
        return path
    return Path(case)


def _in_process(call, *args, **kwargs):
    """A call into agglo._core with agglo's errors as AggloError and the CLI's exit codes."""
    _core = core()
    try:
        return call(*args, **kwargs)
    except _core.InputError as e:
        raise AggloError(2, f"agglo: error: {e}") from e
    except _core.SimulationError as e:
        raise AggloError(3, f"agglo: error: {e}") from e
    except _core.OutputError as e:
        raise AggloError(5, f"agglo: error: an output could not be written: {e}") from e


def run(case, out=None, sets=None, overwrite=False, threads=None, check=True, in_process=False):
    """Runs a case (a dict, or the path of a TOML file) and returns its summary (a dict).

    `sets` are key=value overrides ({"impact.velocity": 5} or ["impact.velocity=5"]); `out` the
    output folder (default: the case's own). Relative paths in a dict case are relative to the
    working directory. Raises AggloError when agglo exits non-zero (with check=True).

    in_process=True runs it in this process through agglo._core (the same code as `agglo run`, no
    executable started; Ctrl-C stops it at a checkpoint as it stops the CLI, AggloError code 130).
    Otherwise the run goes through the executable (agglo_executable())."""
    with tempfile.TemporaryDirectory() as tmp:
        path = _case_file(case, tmp, has_out=out is not None)
        if in_process:
            _core = core()
            set_args = _set_args(sets)
            folder = Path(out) if out is not None else Path(_in_process(_core.case_output_dir, str(path), set_args))
            code = _in_process(_core.run_case, str(path), "" if out is None else str(out), set_args, overwrite, "",
                               int(threads or 0))
            if code != 0 and check:
                raise AggloError(code, f"agglo: error: the run ended with status {code}")
            return json.loads((folder / "summary.json").read_text())
        args = [str(path)]
        if out is not None:
            args += ["--out", str(out)]
        if overwrite:
            args.append("--overwrite")
        r = _run_executable("run", args, sets, threads, check)
        folder = Path(out) if out is not None else None
        if folder is None:
            folder = _output_dir_of(r.stderr)
        return json.loads((folder / "summary.json").read_text())


def resume(folder, sets=None, threads=None, check=True, in_process=False):
    """Continues a stopped run in its own folder from its newest checkpoint (`agglo resume`) and
    returns its summary; `sets` as for run() (impact.duration=T runs on to a longer duration).
    Raises AggloError when it fails (with check=True); in_process=True as for run()."""
    folder = Path(folder)
    if in_process:
        code = _in_process(core().resume_case, str(folder), _set_args(sets), int(threads or 0))
    else:
        code = _run_executable("resume", [str(folder)], sets, threads, check).returncode
    if code != 0 and check:
        raise AggloError(code, f"agglo: error: the resumed run ended with status {code}")
    return json.loads((folder / "summary.json").read_text())


def _run_executable(command, args, sets, threads, check):
    """`agglo COMMAND ARGS --set ... --threads N` as a child process; its CompletedProcess.
    Raises AggloError with agglo's stderr when it exits non-zero (with check=True)."""
    argv = [agglo_executable(), command, *args]
    for s in _set_args(sets):
        argv += ["--set", s]
    if threads:
        argv += ["--threads", str(threads)]
    r = subprocess.run(argv, capture_output=True, text=True, errors="replace")
    if r.returncode != 0 and check:
        raise AggloError(r.returncode, r.stderr)
    return r


def _absolute_paths(case):
    """File keys of a dict case made absolute (the case file itself lives in a temporary folder)."""
    case = {k: (dict(v) if isinstance(v, dict) else v) for k, v in case.items()}
    for table, key in (("material", "file"), ("specimen", "file"), ("specimen", "cache"), ("output", "dir")):
        if isinstance(case.get(table), dict) and key in case[table] and case[table][key]:
            case[table][key] = str(Path(case[table][key]).resolve())
    return case


def _output_dir_of(stderr):
    for line in stderr.splitlines():
        if line.startswith("agglo: case ") and " -> " in line:
            return Path(line.split(" -> ", 1)[1].rsplit(" (", 1)[0])
    raise AggloError(0, "could not tell the output folder from agglo's log; give out=")
