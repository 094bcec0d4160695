"""The reproduction's figures (``itd-pin reproduce``): Figs. 4-9 in the paper's layout and
Fig. 6's pivot sweep, drawn from the results and the runs' series
(:func:`write_figures`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from itd_pin.experiments import paper
from itd_pin.plots import (
    _figure,
    align_zeros,
    base_signal,
    force_label,
    legend_outside,
    save_figure_atomic,
)

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from itd_pin.simulation.result import SimulationResult


def paper_layout(
    pd_res: SimulationResult,
    ff_res: SimulationResult,
    axis: str,
    path: Path,
    factor: float,
    title: str,
) -> Path:
    """Figs. 4-6 in the paper's layout [PNG at ``path``]: (a) the base motion along ``axis``
    and the tool's under PD and PD+FF (PD+FF scaled ×``factor``) [mm or deg], (b) actuator
    1's feed-forward force [N] by component; the written path."""
    plt = _figure()
    from itd_pin.motion import AXES

    k = AXES.index(axis)
    rot = k >= 3
    scale, unit = (np.degrees(1.0), "deg") if rot else (1e3, "mm")
    fig, (ax_a, ax_b) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    t = pd_res.time
    base = base_signal(pd_res, k)
    ax_a.plot(t, base * scale, "k-", label="base (left scale)")
    ax_a.set_ylabel(f"base {axis} [{unit}]")
    ax_r = ax_a.twinx()
    ax_r.plot(t, pd_res.tool_error[:, k] * scale, "C0:", label="tool, PD")
    ax_r.plot(t, ff_res.tool_error[:, k] * scale * factor, "C3--", label=f"tool, PD+FF ×{factor:g}")
    ax_r.set_ylabel(f"tool {axis} [{unit}]")
    align_zeros(ax_a, ax_r)
    lines = ax_a.get_lines() + ax_r.get_lines()
    legend_outside(ax_a, lines, [ln.get_label() for ln in lines])
    ax_a.set_title(f"(a) {title}")
    comps = ff_res.ff_components
    dynamic = ff_res.force_ff[:, 0] - comps.get("gravity", np.zeros_like(ff_res.force_ff))[:, 0]
    ax_b.plot(t, dynamic, "k-", label="sum (without gravity)")
    styles = {
        "tool_inertial": "C1--",
        "slider_inertial": "C2--",
        "normal": "C4:",
        "centripetal": "C5-.",
        "coriolis": "C6:",
    }
    for name, style in styles.items():
        if name in comps and np.abs(comps[name][:, 0]).max() > 0:
            ax_b.plot(t, comps[name][:, 0], style, label=force_label(name), linewidth=1)
    ax_b.set_xlabel("time [s]")
    ax_b.set_ylabel("force, actuator 1 [N]")
    ax_b.set_title("(b) force needed for the feed-forward compensation")
    legend_outside(ax_b)
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def sweep_plot(
    x: ArrayLike,
    pd: ArrayLike,
    ff: ArrayLike,
    xlabel: str,
    path: Path,
    limit: float | None = None,
) -> Path:
    """Figs. 7 and 8: the tool error [m, plotted in mm] under PD and PD+FF against the swept
    ``x`` (Ω [1/s] or the sensor delay [ms]), with the bound ``limit`` [m] if given; the
    written path."""
    plt = _figure()
    fig, ax = plt.subplots(figsize=(6, 4))
    xs = np.asarray(x, dtype=float)
    to_mm = lambda v: np.array([np.nan if e is None else e * 1e3 for e in v])  # noqa: E731
    ax.plot(xs, to_mm(pd), "o-", label="x PD")
    ax.plot(xs, to_mm(ff), "s-", label="x PD+FF")
    if limit is not None:
        ax.axhline(
            limit * 1e3, color="k", linewidth=0.8, linestyle=":", label=f"{limit * 1e3:g} mm"
        )
    ax.set_xlabel(xlabel)
    ax.set_ylabel("x error amplitude [mm]")
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def circle_plot(
    pd_res: SimulationResult, ff_res: SimulationResult, path: Path, exaggerate: float = 5.0
) -> Path:
    """Fig. 9: the tool's circle under PD and PD+FF, its radial error exaggerated
    ``exaggerate`` times [PNG at ``path``], the gyro's σ of the runs in the title (the
    report's headline reading); the written path."""
    plt = _figure()
    spec = pd_res.settings["circle"]
    start = np.array(spec["start"])
    c = start[:3, 3] - spec["radius"] * start[:3, 0]
    fig, ax = plt.subplots(figsize=(5.5, 5.5))
    phi = np.linspace(0, 2 * np.pi, 400)
    ax.plot(
        spec["radius"] * 1e3 * np.cos(phi),
        spec["radius"] * 1e3 * np.sin(phi),
        "k-",
        label="reference",
    )
    for res, style, name in ((pd_res, "C0:", "PD"), (ff_res, "C3--", "PD+FF")):
        mask = res.steady()
        p = res.tool_in_world[mask, :3, 3] - c
        xy = np.column_stack([p @ start[:3, 0], p @ start[:3, 1]])
        r = np.linalg.norm(xy, axis=1)
        r_ex = spec["radius"] + exaggerate * (r - spec["radius"])
        xy_ex = xy / r[:, None] * r_ex[:, None]
        ax.plot(
            xy_ex[:, 0] * 1e3,
            xy_ex[:, 1] * 1e3,
            style,
            linewidth=1,
            label=f"{name} (error ×{exaggerate:g})",
        )
    ax.set_aspect("equal")
    ax.set_xlabel("tool x [mm]")
    ax.set_ylabel("tool y [mm]")
    sigma = pd_res.settings.get("gyro_noise_rad_s")
    noise = "sensor noise" if sigma is None else f"sensor noise, gyro σ {sigma:g} rad/s"
    ax.set_title(f"circle test, 0.1 m/s, {noise}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def pivot_plot(piv: dict, path: Path) -> Path:
    """Fig. 6's pivot sweep [PNG at ``path``]: actuator 1's velocity-to-inertial force ratio
    against the pivot height [mm], first order (with and without the struts' normal term)
    and simulated; the written path."""
    plt = _figure()
    fig, ax = plt.subplots(figsize=(6, 4))
    wide = "model_wide_height_m" in piv
    h = np.array(piv["model_wide_height_m" if wide else "model_height_m"]) * 1e3
    ax.semilogy(
        h,
        piv["model_wide_ratio" if wide else "model_ratio"],
        "k-",
        label="(Coriolis + centripetal) / inertial, first order: θ₀ (√3/2) |c_V / c_I|",
    )
    if wide:
        ax.semilogy(
            h, piv["model_wide_ratio_with_normal"], "C0--", label="with the struts' normal term"
        )
    for key, color, label in (
        ("ratio", "C3", "simulated (closed loop, PD+FF)"),
        ("ratio_with_normal", "C0", "simulated, with the normal term"),
    ):
        pts = [(x * 1e3, r) for x, r in zip(piv["height_m"], piv.get(key, []), strict=False) if r]
        if pts:
            ax.semilogy(*zip(*pts, strict=True), "o", color=color, mfc="none", label=label)
    ax.set_ylim(1e-3, 30.0)  # the pole's spike (the inertial force vanishes) is cut
    ax.axhline(1.0, color="k", linewidth=0.8, linestyle=":")
    ax.axhline(0.3, color="k", linewidth=0.8, linestyle="--", label='0.3 ("same order")')
    ax.set_xlabel("pivot height above the slider joints [mm]")
    ax.set_ylabel("velocity / inertial force, actuator 1")
    ax.set_title("Fig. 6: 1 Hz, 2° rotation about x")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def write_figures(ex: dict, series: dict, out: Path) -> list[Path]:
    """Figs. 4–9 (and Fig. 6's pivot sweep) as PNGs in ``out``; the written paths."""
    figs = []
    for fig, factor, title in (
        ("fig4", 2.0, "12 Hz, 1 mm base translation in x"),
        ("fig5", 50.0, "1 Hz, 20 mm base translation in x"),
        ("fig6", 10.0, "1 Hz, 2° base rotation about x"),
    ):
        pd_res, ff_res = series.get((fig, "none")), series.get((fig, "closed_form"))
        if pd_res is not None and ff_res is not None:
            axis = paper.STIMULI[fig][0]
            figs.append(paper_layout(pd_res, ff_res, axis, out / f"{fig}.png", factor, title))
    figs.append(pivot_plot(ex["fig6"]["pivot"], out / "fig6_pivot.png"))
    figs.append(
        sweep_plot(
            ex["fig7"]["omega"], ex["fig7"]["pd"], ex["fig7"]["ff"], "Ω [1/s]", out / "fig7.png"
        )
    )
    figs.append(
        sweep_plot(
            np.array(ex["fig8"]["delay_s"]) * 1e3,
            ex["fig8"]["pd"],
            ex["fig8"]["ff"],
            "sensor delay [ms]",
            out / "fig8.png",
            limit=0.3e-3,
        )
    )
    if series.get(("fig9", "none")) is not None and series.get(("fig9", "closed_form")) is not None:
        figs.append(
            circle_plot(series[("fig9", "none")], series[("fig9", "closed_form")], out / "fig9.png")
        )
    return figs


__all__ = ["circle_plot", "paper_layout", "pivot_plot", "sweep_plot", "write_figures"]
