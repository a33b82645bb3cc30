"""agglo from Python: run a case, and read a case or campaign folder as numpy arrays.

    import agglo
    summary = agglo.run({"specimen": {"shape": "cube", "equivalent_diameter": 0.008}, ...}, out="outputs/x")
    case = agglo.load_case("outputs/x")      # summary, series, fragments, frames
    table = agglo.load_campaign("outputs/small_campaign")

Pure Python over numpy (h5py for series.h5); pandas is used where it is installed (``as_frame``).
The runs go through the `agglo` executable of this checkout (build/app/agglo, or $AGGLO).
"""
from .case import Case, Frame, load_case, load_frame
from .campaign import load_campaign
from .run import AggloError, agglo_executable, run, to_toml

__all__ = ["AggloError", "Case", "Frame", "agglo_executable", "load_campaign", "load_case", "load_frame", "run",
           "to_toml"]
