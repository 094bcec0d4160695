"""What the two fidelity benchmarks share (the ITD's, :mod:`itd_pin.experiments.fidelity`,
and any chain's, :mod:`itd_pin.experiments.chain_fidelity`): their plants, a cell's tool
error in dB, the markdown tables and the heat map over models × scenarios, a run's stamp
and the files it writes."""

from __future__ import annotations

import datetime
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from itd_pin._io import write_json_atomic, write_text_atomic

PLANTS = ("ideal", "realistic")
"""The two plants each scenario runs against (the benchmarks' module docs)."""


def find_cell(cells: list[dict], scenario: str, model: str, plant_kind: str) -> dict | None:
    """The cell of ``(scenario, model, plant_kind)`` in ``cells``, ``None`` when absent."""
    for c in cells:
        if (c["scenario"], c["model"], c["plant"]) == (scenario, model, plant_kind):
            return c
    return None


def tool_error_db(c: dict | None) -> float | None:
    """Tool error in dB: the transfer factor, or the RMS re 1 m."""
    if c is None or c["tool_error_rms_m"] is None:
        return None
    if c["transfer_db"] is not None:
        return c["transfer_db"]
    return 20.0 * math.log10(c["tool_error_rms_m"])


def markdown_tables(
    cells: list[dict],
    models: Sequence[str],
    scenarios_: Sequence[str],
    heading: Callable[[str], str],
    text: Callable[[dict], str],
) -> list[str]:
    """Lines of one markdown table per plant, models × scenarios; ``heading(plant)`` its
    title, ``text(cell)`` a cell that ran (``failed`` for one that did not)."""
    out = []
    for plant_kind in PLANTS:
        out.append(heading(plant_kind) + "\n")
        out.append("| model | " + " | ".join(scenarios_) + " |")
        out.append("|---|" + "---|" * len(scenarios_))
        for model in models:
            row = [model]
            for s in scenarios_:
                c = find_cell(cells, s, model, plant_kind)
                row.append("failed" if c is None or c["tool_error_rms_m"] is None else text(c))
            out.append("| " + " | ".join(row) + " |")
        out.append("")
    return out


def tool_error_heatmap(
    cells: list[dict],
    models: Sequence[str],
    scenarios_: Sequence[str],
    title: Callable[[str], str],
    path: str | Path,
    figsize: tuple[float, float],
    fontsize: float | None = None,
) -> Path:
    """Heat map (models × scenarios) of the tool error per plant [dB] (:func:`tool_error_db`);
    ``title(plant)`` each panel's title."""
    from itd_pin.plots import _figure, save_figure_atomic

    plt = _figure()
    fig, axes = plt.subplots(1, 2, figsize=figsize, sharey=True)
    for ax, plant_kind in zip(axes, PLANTS, strict=True):
        grid = np.full((len(models), len(scenarios_)), np.nan)
        for i, m in enumerate(models):
            for j, s in enumerate(scenarios_):
                v = tool_error_db(find_cell(cells, s, m, plant_kind))
                grid[i, j] = np.nan if v is None else v
        im = ax.imshow(grid, cmap="viridis_r", aspect="auto")
        for i in range(grid.shape[0]):
            for j in range(grid.shape[1]):
                ax.text(j, i, f"{grid[i, j]:.0f}", ha="center", va="center", color="w", fontsize=8)
        ax.set_xticks(range(len(scenarios_)), scenarios_)
        ax.set_yticks(range(len(models)), models)
        ax.set_title(title(plant_kind), fontsize=fontsize)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def stamp(t0: float) -> dict:
    """``versions``, ``date`` (UTC) and ``wall_time_s`` since ``t0`` (``perf_counter``) of a run."""
    from itd_pin.summary import versions

    return {
        "versions": versions(),
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "wall_time_s": time.perf_counter() - t0,
    }


def write_results(
    res: dict,
    out: Path,
    table_: Callable[[dict], str],
    heatmap_: Callable[[dict, Path], Path],
    json_path: str | Path | None = None,
    log: Callable[[str], object] = print,
) -> dict:
    """Write ``results.json``, ``results.md`` (``table_(res)``) and ``heatmap.png``
    (``heatmap_``) to ``out`` (and the JSON to ``json_path``); ``res``."""
    write_json_atomic(out / "results.json", res)
    write_text_atomic(out / "results.md", table_(res))
    heatmap_(res, out / "heatmap.png")
    if json_path:
        write_json_atomic(json_path, res)
    log(f"done in {res['wall_time_s']:.0f} s; wrote results.json, results.md, heatmap.png to {out}")
    return res
