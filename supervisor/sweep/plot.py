"""The evaluation curves of a recipe's seeds: progress and error per activation of the
executed greedy policy against the trial's step, every seed a thin line, the median and the
interquartile band over the seeds, the criterion and the exploration cut-off marked.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from supervisor.errors import require
from supervisor.fileio import atomic_write_bytes

_UNITS = {"turn": ("rotation per activation (rad)", "translation per activation (m)"),
          "walk": ("forward per activation (m)", "|rotation| per activation (rad)")}


def plot_report(rep: dict[str, Any], path: str | os.PathLike[str]) -> Path:
    """Draw one recipe's report (:func:`~supervisor.sweep.report.recipe_report`) to ``path``
    (PNG or SVG by its suffix); returns the path."""
    require("matplotlib", "sim")
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(path)
    fmt = out.suffix.lstrip(".").lower() or "png"
    labels = _UNITS.get(str(rep.get("task")), ("progress per activation", "error per activation"))
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4), constrained_layout=True)
    crit = rep["criterion"]
    for i, ax in enumerate(axes):
        series = [np.array(c, dtype=float) for c in rep["curves"].values() if c]
        for seed, c in rep["curves"].items():
            a = np.array(c, dtype=float)
            held = int(seed) in rep["held_out_seeds"]
            ax.plot(a[:, 0], a[:, 1 + i], lw=0.7, alpha=0.55,
                    color="tab:blue" if held else "tab:gray")
        if series:
            ts = sorted({float(t) for s in series for t in s[:, 0]})
            cols = [[s[s[:, 0] == t][0, 1 + i] for s in series if (s[:, 0] == t).any()]
                    for t in ts]
            med = [float(np.median(c)) for c in cols]
            q1 = [float(np.percentile(c, 25)) for c in cols]
            q3 = [float(np.percentile(c, 75)) for c in cols]
            ax.fill_between(ts, q1, q3, color="tab:orange", alpha=0.25, lw=0,
                            label="interquartile band")
            ax.plot(ts, med, color="tab:orange", lw=2.0, label="median")
        if i == 0:
            ax.axhline(crit["progress_at_least"], color="tab:green", ls="--", lw=1.0,
                       label=f"criterion ≥ {crit['progress_at_least']:g}")
        else:
            eb = crit["error_below"]
            if eb == "random" and rep["random"]:
                bound = float(np.median([v["error"] for v in rep["random"].values()]))
                ax.axhline(bound, color="tab:red", ls="--", lw=1.0,
                           label="random policy (median)")
            elif eb != "random":
                ax.axhline(float(eb), color="tab:red", ls="--", lw=1.0, label=f"< {eb:g}")
        if rep.get("explore_until") is not None:
            ax.axvline(rep["explore_until"], color="k", ls=":", lw=1.0,
                       label="exploration off")
        ax.set_xlabel("activation of the trial")
        ax.set_ylabel(labels[i])
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    n, k = rep["all"]["n"], rep["all"]["k"]
    fig.suptitle(f"{rep['recipe']}: {k} of {n} seeds meet the criterion "
                 "(blue: held-out seeds, grey: tuning seeds)", fontsize=10)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=90)
    plt.close(fig)
    atomic_write_bytes(out, buf.getvalue())
    return out
