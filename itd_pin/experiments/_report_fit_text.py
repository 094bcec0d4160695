"""The timing fit's prose in ``docs/REPRODUCTION.md``: its section (the grid, the best
overall and the best realisable structure, their rankings) and the leave-one-out
paragraphs and tables (split from :mod:`itd_pin.experiments._report_text`)."""

from __future__ import annotations

import numpy as np

from itd_pin.experiments import timing_fit_report

FIT_COMMAND = "itd-pin reproduce --fit-timing --out docs/reproduction"
"""The fit's command (``make fit-timing``)."""


def _fit_section(fit: dict | None) -> list[str]:
    if not fit:
        return ["No timing fit given (`--fit-results`).", ""]
    best = fit["ranking"][0]
    grid = fit["grid"]
    lines = [
        f"`{FIT_COMMAND}` ({fit['wall_time_s']:.0f} s wall on this shared 2-core machine)"
        f" screens the grid of `itd_pin.experiments.timing_fit`, {grid['structures']}"
        " structures: the base sensor's latency 0 or 1 sample (on every path), a computation"
        " delay of 0 or 1 sample (the force applied one sample after the measurements it"
        " comes from), the base rates sensed or obtained by backward differences of the"
        " measured pose (first and second differences, half a sample and one sample late);"
        " the reference 0–1 and the feed-forward 0–3 samples later still; hold plain or"
        " compensated; gravity from either path. A structure is `realisable` when a 1 kHz"
        " device could run it: every path reads a measurement at least one sample old (the"
        ' paper\'s "at least 1 ms") and the rates are the differences a device computes, not'
        f" the exact twist and acceleration ({grid['realisable']} of them). The analytic"
        f" timing model screens them all; the {len(fit['ranking'])} best overall and the"
        f" {len(fit['ranking_realisable'])} best realisable are simulated, recalibrating the"
        " slider mass to Fig. 4 PD under each, and ranked by the RMS of the distances in dB"
        " to the eight other published numbers"
        f" (Fig. 9 over {grid['fit_seeds']} noise seeds, quick durations);"
        f" {len(fit['also_simulated'])} more structures are simulated for the leave-one-outs.",
        "",
        f"Best overall: {best['describe']}, slider mass"
        f" {best['profile']['slider_mass'] * 1e3:.0f} g, RMS {best['score_db']:.1f} dB, worst"
        f" {best['worst_db']:.1f} dB. That is the `paper` profile; it is not realisable (its"
        " sensor has no latency).",
        "",
        timing_fit_report.fit_table(fit),
        *_loo_section(fit),
        *_realisable_section(fit),
    ]
    screen = [r for r in fit["screen"] if r["score_db"] is not None]
    delayed_ref = [
        r for r in screen if r["profile"]["sensor_delay"] + r["profile"]["reference_delay"] > 0
    ]
    if delayed_ref:
        worst5 = min(r["errors_db"]["fig5_ff"] for r in delayed_ref)
        lines += [
            f"Every structure with a late reference ({len(delayed_ref)} in the grid: a sensor"
            " latency or a reference delay; every realisable one among them) misses"
            f" Fig. 5 PD+FF by at least {worst5:+.0f} dB in the model's screen (full screen:"
            " `docs/reproduction/fit.md`): a reference computed from a base pose even one"
            " sample old leaves A ω τ_r = 20 mm · 6.3 1/s · 1 ms ≈ 0.13 mm (6e-3), two orders"
            " above the paper's 6.5e-5. The paper's Fig. 5 therefore implies an undelayed"
            " reference, and its Fig. 8 a delay on the reference path: they cannot share one"
            " delay on one path, and no loop that reads its sensor at least 1 ms late (the"
            " paper's own statement) reaches its Fig. 5 PD+FF.",
            "",
        ]
    return lines


LOO_SPREAD_DB = 3.0
"""[dB] a left-out number on which the structures scoring as well as the chosen one span more
than this is called decided by the fit (the report's leave-one-out paragraph)."""


def _realisable_section(fit: dict) -> list[str]:
    """The best realisable structure, its ranking and its own leave-one-out."""
    rows = fit.get("ranking_realisable") or []
    if not rows or rows[0]["score_db"] is None:
        return ["No realisable structure was simulated.", ""]
    best, paper_best = rows[0], fit["ranking"][0]
    lines = [
        "### The best realisable structure",
        "",
        f"Best realisable: {best['describe']}, slider mass"
        f" {best['profile']['slider_mass'] * 1e3:.0f} g, RMS {best['score_db']:.1f} dB, worst"
        f" {best['worst_db']:.1f} dB (the best overall: {paper_best['score_db']:.1f} dB). Its"
        " numbers are fit targets too (the same procedure chose it within the realisable"
        " rows); no profile of `itd-pin reproduce` runs it.",
        "",
        timing_fit_report.fit_table(fit, key="ranking_realisable"),
        *_loo_section(fit, "leave_one_out_realisable"),
    ]
    return lines


def _loo_section(fit: dict, key: str = "leave_one_out") -> list[str]:
    """The leave-one-out paragraph and table (``fit[key]``: over the whole grid, or
    ``"leave_one_out_realisable"`` within the realisable rows), if the fit has one."""
    loo = fit.get(key)
    if not loo:
        return []
    realisable = key == "leave_one_out_realisable"
    near = fit["grid"]["loo_near_db"]
    loose = [r for r in loo if r["near_range_db"] and np.ptp(r["near_range_db"]) > LOO_SPREAD_DB]
    worst = max(loo, key=lambda r: abs(r["distance_db"] or 0.0))
    span = timing_fit_report.leave_one_out_span(loo)
    lines = [
        "#### Leave-one-out, best realisable" if realisable else "### Leave-one-out",
        "",
        ("The same within the realisable structures: each" if realisable else "Each")
        + " scored number left out in turn: the screen re-ranks the grid"
        + ("'s realisable rows" if realisable else "")
        + f" without it, its {fit['grid']['simulated']} best are scored on the other seven"
        " simulated numbers, and the chosen structure's value of the left-out number is its"
        " prediction (`timing_fit.leave_one_out`; the simulations are the fit's, only the"
        " score changes). The distances span"
        f" {span[0]:+.1f} … {span[1]:+.1f} dB. Worst: {worst['label']} left out, the procedure"
        f" picks {worst['describe']}, which predicts it {worst['distance_db']:+.1f} dB off"
        f" (while it scores {worst['score_db']:.1f} dB RMS on the other seven).",
        "",
        timing_fit_report.leave_one_out_table(fit, key),
    ]
    if loose:
        lines += [
            "Where the structures scoring within"
            f" {near:g} dB of the chosen one span more than {LOO_SPREAD_DB:g} dB on the left-out"
            " number, the others do not determine it: "
            + "; ".join(
                f"{r['label']} ({r['near']} structures, {r['near_range_db'][0]:+.1f} …"
                f" {r['near_range_db'][1]:+.1f} dB)"
                for r in loose
            )
            + (
                ". These are fit targets in the strict sense: the fit chose them, it did not"
                " predict them."
                if realisable
                else ". Under the paper profile these are fit targets in the strict sense: the"
                " fit chose them, it did not predict them."
            ),
            "",
        ]
    return lines
