"""The identification experiment's presentation: its text summary, its figure and the
results block of ``docs/IDENTIFICATION.md`` (from a report of
:mod:`itd_pin.experiments.identification`)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from itd_pin.exceptions import InvalidInputError

if TYPE_CHECKING:
    from pathlib import Path


def plot(report: dict, path: str | Path) -> Path:
    """Measured vs predicted actuator forces on the held-out run (one panel per actuator)."""
    from itd_pin.plots import _figure, save_figure_atomic

    s = report["_series"]
    plt = _figure()
    n_a = s["measured"].shape[1]
    rows = (n_a + 1) // 2
    fig, axes = plt.subplots(rows, 2, figsize=(11, 7 * rows / 3), sharex=True, squeeze=False)
    if n_a % 2:
        axes[-1, -1].set_visible(False)
    for i, ax in enumerate(axes.ravel()[:n_a]):
        ax.plot(s["time"], s["measured"][:, i], "k", lw=1.2, label="measured (filtered)")
        ax.plot(s["time"], s["identified"][:, i], "C1--", lw=1, label="identified model")
        ax.plot(s["time"], s["nominal"][:, i], "C0:", lw=1, label="nominal model")
        ax.set_title(f"actuator {i}", fontsize=9)
        ax.set_ylabel("force [N]")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(
        f"held-out run: force error RMS {report['validation_force_rms_N'] * 1e3:.1f} mN identified,"
        f" {report['validation_force_rms_nominal_N'] * 1e3:.1f} mN nominal"
    )
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def summary(report: dict) -> str:
    """A short text summary of a report of :func:`simulate_identification` or
    :func:`identify_csv`."""
    lines = [
        f"condition number {report['condition_number']:.3g}; "
        f"{report['n_estimated']} of {report['n_base_parameters']} base parameters estimated",
        f"{'base parameter':42s} {'WLS':>12s} {'± std':>10s} {'consistent':>12s}"
        + (f" {'truth':>12s}" if "truth" in report else ""),
    ]
    for name, v in report["identified"].items():
        if not (name.endswith(".m") or ".m +" in name or "[" in name):
            continue  # masses and friction in the summary; everything in the JSON
        row = f"{name:42s} {v['wls']:12.6g} {v['std']:10.2g} {v['consistent']:12.6g}"
        if "truth" in report:
            row += f" {report['truth'][name]:12.6g}"
        lines.append(row)
    if "truth" in report:
        fr = report["friction_relative_error_max"]
        lines.append(
            f"largest error: masses {report['mass_relative_error_max'] * 100:.2f} % (nominal model "
            f"{report['nominal_mass_relative_error_max'] * 100:.1f} %), friction "
            + ("—" if fr is None else f"{fr * 100:.2f} %")
        )
    if "fig4" in report:
        f4 = report["fig4"]
        db = f4["transfer_db"]
        lines.append(
            "Fig. 4 transfer factor: identified FF {:.2f} dB, true-plant FF {:.2f} dB, nominal FF "
            "{:.2f} dB, PD only {:.2f} dB (identified - true {:+.2f} dB; nominal - identified "
            "{:+.2f} dB)".format(db["identified"], db["true_plant"], db["nominal"], db["pd_only"],
                                 f4["identified_minus_true_db"], f4["nominal_minus_identified_db"])
        )  # fmt: skip
    key, which = (
        ("validation", "held-out run")
        if "validation_force_rms_N" in report
        else ("residual", "the recording itself (in-sample)")
    )
    lines.append(
        f"force error RMS on {which}: {report[f'{key}_force_rms_N'] * 1e3:.1f} mN identified, "
        f"{report[f'{key}_force_rms_nominal_N'] * 1e3:.1f} mN nominal"
    )
    return "\n".join(lines)


RESULTS_COMMAND = (
    "itd-pin identify --simulate --perturb-mode scale --perturb 0.2 --fig4 "
    "--json docs/identification/simulate.json --plot docs/identification/validation.png "
    "--report docs/IDENTIFICATION.md"
)


def results_section(report: dict) -> str:
    """The results block of ``docs/IDENTIFICATION.md`` from a ``--simulate --fig4`` report
    (a test keeps the document equal to this of the committed JSON)."""
    cons = report["consistent"]
    lines = [
        f"Measured by `{RESULTS_COMMAND}` (masses and inertias x {1 + report['perturb']:g}, "
        f"friction on, {report['duration_s']:g} s at 1 kHz, seed {report['seed']}; "
        f"{report['n_estimated']} of {report['n_base_parameters']} base parameters estimated, "
        f"condition number {report['condition_number']:.3g}):",
        "",
        "| quantity | WLS | physically consistent | nominal model |",
        "|---|---|---|---|",
        f"| largest mass error | {report['mass_relative_error_max'] * 100:.2f} % | "
        f"{cons['mass_relative_error_max'] * 100:.2f} % | "
        f"{report['nominal_mass_relative_error_max'] * 100:.1f} % |",
        f"| largest friction error | {report['friction_relative_error_max'] * 100:.2f} % | "
        f"{cons['friction_relative_error_max'] * 100:.2f} % | (none modelled) |",
        f"| force error RMS, held-out {report['validation_duration_s']:g} s run | "
        f"{report['validation_force_rms_N'] * 1e3:.1f} mN | "
        f"{cons['validation_force_rms_N'] * 1e3:.1f} mN | "
        f"{report['validation_force_rms_nominal_N'] * 1e3:.1f} mN |",
    ]
    if "fig4" in report:
        f4 = report["fig4"]
        db = f4["transfer_db"]
        lines += [
            "",
            "Fig. 4 (12 Hz, 1 mm, Ω = 60 1/s, 1 ms sample and delay) on that plant, transfer "
            "factor of the tool error:",
            "",
            "| feed-forward | transfer factor |",
            "|---|---|",
            f"| identified model (WLS) | {db['identified']:.2f} dB |",
            f"| the true plant's (its parameters and friction) | {db['true_plant']:.2f} dB |",
            f"| nominal model (Pinocchio, distributed) | {db['nominal']:.2f} dB |",
            f"| none (PD only) | {db['pd_only']:.2f} dB |",
            "",
            f"Identified minus true-plant: {f4['identified_minus_true_db']:+.2f} dB (within 1 dB); "
            f"the identified model beats the nominal one by "
            f"{f4['nominal_minus_identified_db']:.1f} dB.",
        ]
    return "\n".join(lines)


DOC_MARKERS = ("<!-- identification-results:start -->\n", "\n<!-- identification-results:end -->")


def updated_doc(text: str, report: dict) -> str:
    """``docs/IDENTIFICATION.md`` text with its results block replaced by
    :func:`results_section` of ``report``."""
    start, end = DOC_MARKERS
    if start not in text or end not in text:
        raise InvalidInputError("--report", f"the document has no {start.strip()} ... block")
    head, rest = text.split(start, 1)
    _, tail = rest.split(end, 1)
    return head + start + results_section(report) + end + tail
