"""Reading a campaign folder: campaign.csv as one table."""
from pathlib import Path

from .case import _read_csv


def load_campaign(folder, as_frame=False):
    """campaign.csv (one row per case) as name -> numpy column, or a pandas DataFrame with
    as_frame=True. Its provenance is beside it, in campaign.json."""
    table = _read_csv(Path(folder) / "campaign.csv")
    if as_frame:
        import pandas as pd
        return pd.DataFrame(table)
    return table
