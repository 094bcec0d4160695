"""The timing fit's written output (``itd-pin reproduce --fit-timing``): its Markdown
tables (the ranking, the leave-one-out, the analytic screen) and :func:`run_fit`, which
runs :func:`~itd_pin.experiments.timing_fit.fit` and writes ``fit.json`` and ``fit.md``."""

from __future__ import annotations

from typing import TYPE_CHECKING

from itd_pin.experiments.timing_fit import LOO_NEAR_DB, MODELLED, NUMBERS, fit

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    from itd_pin.experiments.executor import DaskClient


def fit_table(res: dict, top: int | None = None, key: str = "ranking") -> str:
    """Markdown ranking: score, calibrated mass and each number's distance in dB (``key``:
    ``"ranking"``, or ``"also_simulated"`` for the leave-one-out's other structures)."""
    head = "| rank | structure | slider mass | score (RMS dB) | " + " | ".join(
        lab for _, lab, _ in NUMBERS
    )
    rows = [head + " |", "|" + "---|" * (4 + len(NUMBERS))]
    for k, r in enumerate(res[key][:top] if top else res[key], 1):
        if r["score_db"] is None:
            rows.append(f"| {k} | {r['describe']} | — | {r['status']} |" + " — |" * len(NUMBERS))
            continue
        errs = " | ".join(
            "—" if r["errors_db"][key] is None else f"{r['errors_db'][key]:+.1f}"
            for key, _, _ in NUMBERS
        )
        rows.append(
            f"| {k} | {r['describe']} | {r['profile']['slider_mass'] * 1e3:.0f} g |"
            f" {r['score_db']:.1f} | {errs} |"
        )
    return "\n".join(rows) + "\n"


def leave_one_out_table(res: dict) -> str:
    """Markdown: the :func:`leave_one_out` rows of a fit (``res["leave_one_out"]``)."""
    rows = [
        "| left out | structure chosen | slider mass | score of the others (RMS dB) | predicted"
        " | paper | distance | within "
        f"{LOO_NEAR_DB:g} dB (their distance on it) |",
        "|" + "---|" * 8,
    ]
    for r in res["leave_one_out"]:
        unit, scale = (" ms", 1e3) if r["left_out"] == "fig8_delay" else ("", 1.0)
        if r["left_out"].startswith("fig9"):
            unit, scale = (" mm", 1e3)
        pred = "—" if r["predicted"] is None else f"{r['predicted'] * scale:.3g}{unit}"
        dist = "—" if r["distance_db"] is None else f"{r['distance_db']:+.1f} dB"
        rng = r["near_range_db"]
        near = f"{r['near']}" + ("" if rng is None else f" ({rng[0]:+.1f} … {rng[1]:+.1f} dB)")
        rows.append(
            f"| {r['label']} | {r['describe']} | {r['slider_mass'] * 1e3:.0f} g |"
            f" {r['score_db']:.1f} | {pred} | {r['paper'] * scale:.3g}{unit} | {dist} | {near} |"
        )
    return "\n".join(rows) + "\n"


def screen_table(res: dict) -> str:
    """Markdown: the analytic screen of the whole grid (distances in dB, model only)."""
    labels = {key: lab for key, lab, _ in NUMBERS}
    rows = [
        "| structure | slider mass (model) | model score (RMS dB) | "
        + " | ".join(labels[k] for k in MODELLED)
        + " |",
        "|" + "---|" * (3 + len(MODELLED)),
    ]
    for r in res["screen"]:
        if r["score_db"] is None:
            rows.append(f"| {r['describe']} | no mass reaches 0.3 | — |" + " — |" * len(MODELLED))
            continue
        errs = " | ".join(
            "—" if r["errors_db"][k] is None else f"{r['errors_db'][k]:+.1f}" for k in MODELLED
        )
        rows.append(
            f"| {r['describe']} | {r['slider_mass'] * 1e3:.0f} g | {r['score_db']:.1f} | {errs} |"
        )
    return "\n".join(rows) + "\n"


def run_fit(
    out_dir: str | Path,
    executor: str | DaskClient = "process",
    json_path: str | Path | None = None,
    log: Callable[[str], object] = print,
) -> dict:
    """``--fit-timing``: the fit, written to ``out_dir``/fit.json and fit.md."""
    from pathlib import Path

    from itd_pin._io import jsonable, write_json_atomic, write_text_atomic

    res = fit(executor, log=log)
    out = Path(out_dir)
    write_json_atomic(out / "fit.json", jsonable(res))
    if json_path:
        write_json_atomic(json_path, jsonable(res))
    write_text_atomic(
        out / "fit.md",
        "## Simulated (best by the model's screen)\n\n"
        + fit_table(res)
        + "\n## Leave-one-out (the fit run again without each number)\n\n"
        + leave_one_out_table(res)
        + "\n## Simulated for the leave-one-out only\n\n"
        + fit_table(res, key="also_simulated")
        + "\n## Screen (analytic model, whole grid)\n\n"
        + screen_table(res),
    )
    log(f"fit done in {res['wall_time_s']:.0f} s; wrote fit.json and fit.md to {out}")
    return res


__all__ = ["fit_table", "leave_one_out_table", "run_fit", "screen_table"]
