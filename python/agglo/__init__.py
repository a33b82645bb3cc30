"""agglo from Python: run a case, and read a case or campaign folder as numpy arrays.

    import agglo
    summary = agglo.run({"specimen": {"shape": "cube", "equivalent_diameter": 0.008}, ...}, out="outputs/x")
    case = agglo.load_case("outputs/x")      # summary, series, fragments, frames
    table = agglo.load_campaign("outputs/small_campaign")

    summary = agglo.run("configs/cases/default.toml", out="outputs/y", in_process=True)  # no executable
    sp = agglo.specimen("configs/cases/default.toml")   # particles and bonds as the run makes them
    lump = agglo.read_agglomerate("outputs/pack.h5")    # the engine's reader

The readers are pure Python over numpy (h5py for series.h5); pandas is used where it is installed
(``as_frame``). run() goes through the `agglo` executable of this checkout (build/app/agglo, or
$AGGLO), or with in_process=True through the compiled agglo._core, which also gives specimen()
and read_agglomerate() (built by scripts/build where pybind11 is installed: core_available()).
"""
from .case import Case, Frame, load_case, load_frame
from .campaign import load_campaign
from .run import AggloError, agglo_executable, core_available, resume, run, to_toml
from .specimen import Agglomerate, Bonds, Specimen, read_agglomerate, specimen

__all__ = ["Agglomerate", "AggloError", "Bonds", "Case", "Frame", "Specimen", "agglo_executable", "core_available",
           "load_campaign", "load_case", "load_frame", "read_agglomerate", "resume", "run", "specimen", "to_toml"]
