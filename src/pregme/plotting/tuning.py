"""The tuner's convergence figure: the training objective against the evaluations, per search.

Input: the preset records of ``pregme tune`` (:mod:`pregme.experiments.tune_controller`), each with
``searches`` (one per search seed: its ``curve`` rows ``[evaluation, cost_cm, best_cm]``) or, for a
single search's record, its own ``curve``. One panel per record (a controller's row), one line per
search seed: the best flown objective so far (cm, log scale: the failure penalty is 1000 cm), the
start's objective dashed. Object API, Agg canvas, as :mod:`pregme.plotting.figures`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def _searches(record: dict) -> list[tuple[int, np.ndarray]]:
    if record.get("searches"):
        return [(s["search_seed"], np.asarray(s["curve"], dtype=float)) for s in record["searches"]]
    return [(record["optimiser"]["search_seed"], np.asarray(record["curve"]["rows"], dtype=float))]


def convergence_figure(records: Sequence[dict]) -> Figure:
    """One panel per record: best training objective so far (cm) against evaluations."""
    n = len(records)
    fig = Figure(figsize=(6.0, 2.6 * max(n, 1)))
    FigureCanvasAgg(fig)
    for k, record in enumerate(records):
        ax = fig.add_subplot(max(n, 1), 1, k + 1)
        for seed, rows in _searches(record):
            if rows.size:
                ax.step(rows[:, 0], rows[:, 2], where="post", label=f"search seed {seed}")
        start = record.get("start", {}).get("search_objective_cm")
        if start is not None:
            ax.axhline(start, color="0.5", linestyle="--", linewidth=1.0, label="start")
        ax.set_yscale("log")
        finals = [rows[-1, 2] for _, rows in _searches(record) if rows.size]
        if start is not None and 0 < start < 1000.0:  # a failing start (1000 cm a flight) would flatten the rest
            ax.set_ylim(top=max([5.0 * start] + [1.5 * f for f in finals if f < 1000.0]))
        ax.set_ylabel("best objective, cm")
        agreement = record.get("agreement")
        note = "" if not agreement else f"; spread {100 * agreement['spread']:.1f} %"
        ax.set_title(f"{record.get('label', record.get('controller', ''))}{note}", fontsize=10)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    if records:
        fig.axes[-1].set_xlabel("evaluations (the starts first)")
    fig.tight_layout()
    return fig


def save_convergence(records: Sequence[dict], path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    convergence_figure(records).savefig(path, dpi=100)
    return path
