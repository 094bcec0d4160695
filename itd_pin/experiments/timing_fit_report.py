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


def _realisable(row: dict) -> str:
    return "yes" if row.get("realisable") else "no"


def fit_table(res: dict, top: int | None = None, key: str = "ranking") -> str:
    """Markdown ranking: realisable or not, score, calibrated mass and each number's
    distance in dB (``key``: ``"ranking"``, ``"ranking_realisable"``, or
    ``"also_simulated"`` for the leave-one-out's other structures)."""
    head = "| rank | structure | realisable | slider mass | score (RMS dB) | " + " | ".join(
        lab for _, lab, _ in NUMBERS
    )
    rows = [head + " |", "|" + "---|" * (5 + len(NUMBERS))]
    for k, r in enumerate(res[key][:top] if top else res[key], 1):
        if r["score_db"] is None:
            rows.append(
                f"| {k} | {r['describe']} | {_realisable(r)} | — | {r['status']} |"
                + " — |" * len(NUMBERS)
            )
            continue
        errs = " | ".join(
            "—" if r["errors_db"][key] is None else f"{r['errors_db'][key]:+.1f}"
            for key, _, _ in NUMBERS
        )
        rows.append(
            f"| {k} | {r['describe']} | {_realisable(r)} |"
            f" {r['profile']['slider_mass'] * 1e3:.0f} g | {r['score_db']:.1f} | {errs} |"
        )
    return "\n".join(rows) + "\n"


def leave_one_out_span(rows: list[dict]) -> tuple[float, float] | None:
    """[dB] the smallest and largest distance of a leave-one-out's predictions (``None``
    if none has one)."""
    dist = [r["distance_db"] for r in rows if r["distance_db"] is not None]
    return (min(dist), max(dist)) if dist else None


def leave_one_out_table(res: dict, key: str = "leave_one_out") -> str:
    """Markdown: the :func:`leave_one_out` rows of a fit (``res[key]``: ``"leave_one_out"``
    over the whole grid, ``"leave_one_out_realisable"`` within the realisable rows)."""
    rows = [
        "| left out | structure chosen | slider mass | score of the others (RMS dB) | predicted"
        " | paper | distance | within "
        f"{LOO_NEAR_DB:g} dB (their distance on it) |",
        "|" + "---|" * 8,
    ]
    for r in res[key]:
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
        "| structure | realisable | slider mass (model) | model score (RMS dB) | "
        + " | ".join(labels[k] for k in MODELLED)
        + " |",
        "|" + "---|" * (4 + len(MODELLED)),
    ]
    for r in res["screen"]:
        if r["score_db"] is None:
            rows.append(
                f"| {r['describe']} | {_realisable(r)} | no mass reaches 0.3 | — |"
                + " — |" * len(MODELLED)
            )
            continue
        errs = " | ".join(
            "—" if r["errors_db"][k] is None else f"{r['errors_db'][k]:+.1f}" for k in MODELLED
        )
        rows.append(
            f"| {r['describe']} | {_realisable(r)} | {r['slider_mass'] * 1e3:.0f} g |"
            f" {r['score_db']:.1f} | {errs} |"
        )
    return "\n".join(rows) + "\n"


def fit_markdown(res: dict) -> str:
    """``fit.md``: the best overall and the best realisable structure, both rankings, both
    leave-one-outs, the other simulated structures and the whole screen."""
    best, best_r = res["ranking"][0], (res.get("ranking_realisable") or [None])[0]
    lines = [
        "# The timing fit (`itd-pin reproduce --fit-timing`)",
        "",
        f"Best overall: {best['describe']} (realisable: {_realisable(best)}),"
        f" RMS {best['score_db']:.1f} dB.",
    ]
    if best_r is not None and best_r["score_db"] is not None:
        lines.append(f"Best realisable: {best_r['describe']}, RMS {best_r['score_db']:.1f} dB.")
    for title, key in (
        ("overall (the whole grid)", "leave_one_out"),
        ("realisable", "leave_one_out_realisable"),
    ):
        span = leave_one_out_span(res.get(key, []))
        if span:
            lines.append(f"Leave-one-out, {title}: distances {span[0]:+.1f} … {span[1]:+.1f} dB.")
    return (
        "\n".join(lines)
        + "\n\n## Simulated, best overall (by the model's screen)\n\n"
        + fit_table(res)
        + "\n## Leave-one-out, best overall (the fit run again without each number)\n\n"
        + leave_one_out_table(res)
        + "\n## Simulated, best realisable\n\n"
        + fit_table(res, key="ranking_realisable")
        + "\n## Leave-one-out, best realisable (within the realisable structures)\n\n"
        + leave_one_out_table(res, "leave_one_out_realisable")
        + "\n## Simulated for the leave-one-out only\n\n"
        + fit_table(res, key="also_simulated")
        + "\n## Screen (analytic model, whole grid)\n\n"
        + screen_table(res)
    )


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
    write_text_atomic(out / "fit.md", fit_markdown(res))
    log(f"fit done in {res['wall_time_s']:.0f} s; wrote fit.json and fit.md to {out}")
    return res


__all__ = [
    "fit_markdown",
    "fit_table",
    "leave_one_out_span",
    "leave_one_out_table",
    "run_fit",
    "screen_table",
]
