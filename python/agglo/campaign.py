"""Reading a campaign folder: campaign.csv (one row per run) and the ensemble tables beside it."""
from pathlib import Path

import numpy as np

from .case import _read_csv

# the tables `agglo campaign` writes (docs/config.md, "Campaigns"); resolution.csv only with two
# resolutions or more
TABLES = ("campaign", "conditions", "comparisons", "correlations", "resolution", "fragment_sizes")


def load_campaign(folder, as_frame=False, table="campaign"):
    """A campaign table as name -> numpy column, or a pandas DataFrame with as_frame=True:
    `campaign` (one row per case), `conditions` (each condition's ensemble: n, mean, std, sem,
    95 % interval per quantity), `comparisons` (differences between conditions with their
    intervals and verdicts), `correlations` (Spearman's rho with sphericity), `resolution` (the
    resolution check) or `fragment_sizes`. Columns of true/false (`resolved`, `paired`,
    `converged`) are booleans; an empty cell of a number column is NaN (nothing to say). The
    provenance is beside the tables, in campaign.json."""
    if table not in TABLES:
        raise ValueError(f"unknown campaign table {table!r}: one of {', '.join(TABLES)}")
    path = Path(folder) / f"{table}.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path}: not written by this campaign" +
                                (" (it has one resolution)" if table == "resolution" else ""))
    columns = _read_csv(path)
    for name, column in columns.items():
        if column.dtype == object and len(column) and all(x in ("true", "false", "") for x in column):
            if all(x in ("true", "false") for x in column):
                columns[name] = np.array([x == "true" for x in column])
    if as_frame:
        import pandas as pd
        return pd.DataFrame(columns)
    return columns
