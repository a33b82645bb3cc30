#!/usr/bin/python3
"""Redraws a campaign's damage ratio against sphericity (the figure agglo campaign writes as
figures/damage_ratio_vs_sphericity_vV.png, e.g. docs/images/damage_ratio_vs_sphericity_small_v40.png)
from campaign.csv alone, with the agglo Python package: a line per impact mode, each shape named,
the mean over seeds with its standard deviation as error bars where a condition has replicates.

    PYTHONPATH=python python3 python/examples/damage_vs_sphericity.py outputs/small_campaign --velocity 40 \\
        --out damage_v40.svg        (and .png beside it)
"""
import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import agglo  # noqa: E402


def conditions(table, velocity, quantity="damage_ratio"):
    """{mode: [(sphericity, shape, mean, std, n)]} of the completed cases at `velocity`."""
    ok = (table["status"] == "completed") & np.isclose(table["velocity"], velocity)
    out = {}
    for mode in sorted(set(table["mode"][ok])):
        rows = []
        for shape in sorted(set(table["shape"][ok & (table["mode"] == mode)])):
            pick = ok & (table["mode"] == mode) & (table["shape"] == shape)
            v = table[quantity][pick].astype(float)
            rows.append((float(table["sphericity"][pick][0]), shape, v.mean(), v.std(ddof=1) if v.size > 1 else 0.0,
                         v.size))
        out[mode] = sorted(rows)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("campaign", help="campaign folder (with campaign.csv)")
    ap.add_argument("--velocity", type=float, required=True, help="impact velocity, m/s")
    ap.add_argument("--out", default="damage_vs_sphericity.svg", help="figure (.svg or .pdf; a .png is written beside it)")
    a = ap.parse_args()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    data = conditions(agglo.load_campaign(a.campaign), a.velocity)
    if not data:
        sys.exit(f"no completed case at {a.velocity} m/s in {a.campaign}")
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for mode, rows in data.items():
        s, names, mean, std, n = zip(*rows)
        ax.errorbar(s, mean, yerr=std if max(n) > 1 else None, marker="o", capsize=3, label=mode)
        if mode == sorted(data)[0]:
            for x, y, name in zip(s, mean, names):
                ax.annotate(name, (x, y), textcoords="offset points", xytext=(4, 6), fontsize=8)
    ax.set_xlabel("sphericity")
    ax.set_ylabel("damage ratio (broken / initial bonds)")
    ax.set_title(f"damage ratio against sphericity, {a.velocity:g} m/s")
    ax.legend(title="mode", loc="center left", bbox_to_anchor=(1.02, 0.5))
    fig.tight_layout()
    out = Path(a.out)
    fig.savefig(out)
    fig.savefig(out.with_suffix(".png"), dpi=150)
    print(f"wrote {out} and {out.with_suffix('.png')}")


if __name__ == "__main__":
    main()
