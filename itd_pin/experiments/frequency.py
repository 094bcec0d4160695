"""Frequency-response studies: Bode curves, the tremor band, a workspace map, a delay study.

Everything here is computed by :func:`itd_pin.analysis.frequency_responses`
(the linearised sampled loop); the JSON layouts are those of ``itd-pin bode``
(``docs/FREQUENCY.md``).
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import product
from pathlib import Path

import numpy as np

from itd_pin.analysis import TREMOR_BAND_HZ, frequency_responses, output_points
from itd_pin.control.controller import ControllerConfig
from itd_pin.control.feedforward import feeds_forward
from itd_pin.control.feedforward import names as feedforward_names
from itd_pin.exceptions import InvalidInputError
from itd_pin.experiments.executor import progress_over
from itd_pin.motion import AXES
from itd_pin.robots.itd2.robot import Robot
from itd_pin.simulation.plant import PlantConfig

BAND_POINTS = 41
"""Frequencies sampled (linearly) across the tremor band for its worst case."""
MICRON_ATTENUATION_DB = 15.0
"""[dB] the attenuation of hand motion the Micron instrument is judged by (literature)."""
DEFAULT_DELAYS_S = tuple(k * 0.5e-3 for k in range(11))
"""[s] the delay study's delays: 0 to 5 ms."""


def _db(x):
    return 20.0 * np.log10(np.maximum(np.asarray(x, dtype=float), 1e-300))


def _check_names(axes, feedforwards, robot, point, plant) -> None:
    """The axes, the feed-forward names and the output point (the robot's own,
    :func:`~itd_pin.analysis.output_points`), before the work."""
    names = output_points(robot, plant)
    if point not in names:
        raise InvalidInputError("point", f"expected one of {names}, got {point!r}")
    if not axes or any(a not in AXES for a in axes):
        raise InvalidInputError("axes", f"expected a non-empty subset of {AXES}, got {axes!r}")
    offered = feedforward_names(robot)
    if not feedforwards or any(f not in offered for f in feedforwards):
        raise InvalidInputError(
            "feedforward", f"expected a non-empty subset of {offered}, got {feedforwards!r}"
        )


def _band_worst(responses, feedforwards, axes, point) -> dict:
    worst: dict = {}
    for ff, fr in zip(feedforwards, responses, strict=True):
        worst[ff] = {}
        for axis in axes:
            mag = fr.transfer(axis, point)
            k = int(np.argmax(mag))
            worst[ff][axis] = {
                "transfer": float(mag[k]),
                "db": float(_db(mag[k])),
                "frequency_hz": float(fr.frequency_hz[k]),
            }
    return worst


def bode(
    robot: Robot,
    frequencies_hz: np.ndarray,
    axes: Sequence[str] = AXES,
    feedforwards: Sequence[str] = ("none", "closed_form"),
    delay: float = 1e-3,
    omega: float = 60.0,
    point: str = "tool",
    plant: PlantConfig | None = None,
    tool_in_base: np.ndarray | None = None,
) -> dict:
    """The ``itd-pin bode`` JSON: one curve per axis and controller, and the tremor band.

    ``transfer`` is ``|deviation on the axis| / |base amplitude on the same axis|`` (what
    ``simulate()`` calls the transfer factor); ``tremor_band.worst_transfer[ff][axis]``
    is its largest value on a dense grid over 8–12 Hz.
    """
    axes, feedforwards = list(axes), list(feedforwards)
    _check_names(axes, feedforwards, robot, point, plant)
    pose = robot.params.tool_home_in_base if tool_in_base is None else tool_in_base
    cfgs = [ControllerConfig(omega=omega, feedforward=ff) for ff in feedforwards]
    kw = {"delay": delay, "plant": plant}
    responses = frequency_responses(robot, pose, cfgs, frequencies_hz, **kw)
    band = frequency_responses(robot, pose, cfgs, np.linspace(*TREMOR_BAND_HZ, BAND_POINTS), **kw)
    curves = []
    for ff, fr in zip(feedforwards, responses, strict=True):
        for axis in axes:
            curves.append(
                {
                    "axis": axis,
                    "controller": ff,
                    "delay_s": float(delay),
                    "point": point,
                    "transfer": fr.transfer(axis, point).tolist(),
                    "phase_deg": fr.phase_deg(axis, point).tolist(),
                }
            )
    return {
        "frequency_hz": responses[0].frequency_hz.tolist(),
        "curves": curves,
        "tremor_band": {
            "f_lo_hz": TREMOR_BAND_HZ[0],
            "f_hi_hz": TREMOR_BAND_HZ[1],
            "worst_transfer": _band_worst(band, feedforwards, axes, point),
        },
        "settings": {
            "omega_rad_s": float(omega),
            "sample_time_s": responses[0].settings["sample_time_s"],
            **{  # the robot's own key, where its hooks write one (the ITD II's)
                k: responses[0].settings[k]
                for k in ("plant_strut_model",)
                if k in responses[0].settings
            },
            "tool_in_base": responses[0].settings["tool_in_base"],
            "method": "linearised sampled-data loop (itd_pin.analysis.frequency_response)",
        },
    }


def workspace_map(
    robot: Robot,
    n: int = 5,
    axes: Sequence[str] = AXES,
    feedforwards: Sequence[str] = ("none", "closed_form"),
    delay: float = 1e-3,
    omega: float = 60.0,
    point: str = "tool",
    plant: PlantConfig | None = None,
    heights: Sequence[float] = (-1.0, 0.0, 1.0),
    band_points: int = 21,
) -> dict:
    """Worst tremor-band transfer (over the band and ``axes``) on an ``n × n`` grid of tool
    positions spanning the workspace in x and y, home orientation, at each height
    (fractions of ``workspace_translation[2]`` about home; default its ends and home).

    Args:
        band_points: frequencies across 8–12 Hz (default 21: every 0.2 Hz).
    """
    axes, feedforwards = list(axes), list(feedforwards)
    _check_names(axes, feedforwards, robot, point, plant)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise InvalidInputError("n", f"grid points per axis must be an integer >= 2, got {n!r}")
    p = getattr(robot, "params", None)
    if not hasattr(p, "workspace_translation"):
        raise InvalidInputError(
            "robot",
            "the workspace map spans the ITD II's workspace (params.workspace_translation); "
            f"got {type(robot).__name__}",
        )
    half = p.workspace_translation
    xs = np.linspace(-half[0], half[0], n)
    ys = np.linspace(-half[1], half[1], n)
    zs = np.asarray(heights, dtype=float) * half[2]
    if zs.ndim != 1 or zs.size == 0 or np.any(np.abs(zs) > half[2]) or not np.all(np.isfinite(zs)):
        raise InvalidInputError("heights", f"expected fractions in [-1, 1], got {heights!r}")
    cfgs = [ControllerConfig(omega=omega, feedforward=ff) for ff in feedforwards]
    band = np.linspace(*TREMOR_BAND_HZ, band_points)
    worst = np.empty((len(feedforwards), zs.size, n, n))
    which = np.empty(worst.shape, dtype=object)
    grid = product(enumerate(zs), enumerate(xs), enumerate(ys))  # z, then x, then y
    for (iz, z), (ix, x), (iy, y) in progress_over(grid, "workspace map", zs.size * n * n):
        pose = p.tool_home_in_base.copy()
        pose[:3, 3] += [x, y, z]
        frs = frequency_responses(robot, pose, cfgs, band, delay=delay, plant=plant)
        for ic, fr in enumerate(frs):
            mags = np.array([fr.transfer(a, point).max() for a in axes])
            worst[ic, iz, ix, iy] = mags.max()
            which[ic, iz, ix, iy] = axes[int(np.argmax(mags))]
    maps = [
        {
            "controller": ff,
            "worst_transfer": worst[ic].tolist(),
            "worst_axis": which[ic].tolist(),
            "max_transfer": float(worst[ic].max()),
            "min_transfer": float(worst[ic].min()),
        }
        for ic, ff in enumerate(feedforwards)
    ]
    return {
        "grid": {"x_m": xs.tolist(), "y_m": ys.tolist(), "z_m": zs.tolist()},
        "layout": "worst_transfer[z][x][y], tool position offset from home in base axes",
        "axes": axes,
        "point": point,
        "delay_s": float(delay),
        "omega_rad_s": float(omega),
        "tremor_band": {
            "f_lo_hz": TREMOR_BAND_HZ[0],
            "f_hi_hz": TREMOR_BAND_HZ[1],
            "points": int(band_points),
        },
        "maps": maps,
    }


def check_delays(delays: Sequence[float]) -> list[float]:
    """The delay study's delays [s] as floats: at least one, each finite and >= 0 (what
    :func:`delay_study` checks first; a caller may check them before other work).

    Raises:
        InvalidInputError: ``delays`` empty, or a delay not a finite number >= 0.
    """
    try:
        values = [float(d) for d in delays]
    except (TypeError, ValueError):
        values = [float("nan")]
    if not values:
        raise InvalidInputError("delays", "expected at least one delay [s]")
    if any(not np.isfinite(d) or d < 0 for d in values):
        raise InvalidInputError(
            "delays", f"expected delays >= 0 s, got {', '.join(map(str, delays))}"
        )
    return values


def delay_study(
    robot: Robot,
    delays: Sequence[float] = DEFAULT_DELAYS_S,
    axes: Sequence[str] = AXES,
    feedforwards: Sequence[str] = ("none", "closed_form"),
    omega: float = 60.0,
    point: str = "tool",
    plant: PlantConfig | None = None,
    tool_in_base: np.ndarray | None = None,
) -> dict:
    """Worst tremor-band attenuation (−20 log10 of the worst transfer) against sensor delay
    (at ``tool_in_base``, default the ITD II's home pose)."""
    axes, feedforwards = list(axes), list(feedforwards)
    delays = check_delays(delays)
    _check_names(axes, feedforwards, robot, point, plant)
    pose = robot.params.tool_home_in_base if tool_in_base is None else tool_in_base
    band = np.linspace(*TREMOR_BAND_HZ, BAND_POINTS)
    cfgs = [ControllerConfig(omega=omega, feedforward=ff) for ff in feedforwards]
    rows = {ff: {a: [] for a in axes} for ff in feedforwards}
    for d in progress_over(delays, "delay study"):
        frs = frequency_responses(robot, pose, cfgs, band, delay=d, plant=plant)
        for ff, fr in zip(feedforwards, frs, strict=True):
            for a in axes:
                rows[ff][a].append(float(-_db(fr.transfer(a, point).max())))
    curves = []
    for ff in feedforwards:
        per_axis = rows[ff]
        overall = np.min(np.array([per_axis[a] for a in axes]), axis=0)
        curves.append(
            {
                "controller": ff,
                "attenuation_db": overall.tolist(),
                "per_axis_attenuation_db": per_axis,
                "max_delay_for_micron_s": _largest_delay(delays, overall, MICRON_ATTENUATION_DB),
            }
        )
    return {
        "delay_s": delays,
        "curves": curves,
        "axes": axes,
        "point": point,
        "omega_rad_s": float(omega),
        "target_attenuation_db": MICRON_ATTENUATION_DB,
        "tremor_band": {"f_lo_hz": TREMOR_BAND_HZ[0], "f_hi_hz": TREMOR_BAND_HZ[1]},
    }


def _largest_delay(delays, attenuation, target) -> float | None:
    """Largest delay [s] whose attenuation still meets ``target`` (linear interpolation)."""
    best = None
    for k, (d, a) in enumerate(zip(delays, attenuation, strict=True)):
        if a >= target:
            best = d
            continue
        if k > 0 and attenuation[k - 1] >= target:
            a0, d0 = attenuation[k - 1], delays[k - 1]
            best = d0 + (a0 - target) / (a0 - a) * (d - d0)
        break
    return None if best is None else float(best)


# ------------------------------------------------------------------ figures
def controller_label(ff: str) -> str:
    """``"PD"`` for a feed-forward that feeds nothing forward (the registry's
    :func:`~itd_pin.control.feedforward.feeds_forward`: ``"none"``), else ``"PD+FF name"``."""
    return f"PD+FF {ff}" if feeds_forward(ff) else "PD"


def plot_bode(data: dict, path: str | Path, overlay: list[dict] | None = None) -> Path:
    """One panel per axis: magnitude [dB] vs frequency [Hz] (log), one curve per
    controller, the tremor band shaded; ``overlay``: simulated points ``{"axis",
    "frequency_hz", "transfer", "label"}`` drawn as markers on their axis' panel."""
    from itd_pin.plots import _figure, save_figure_atomic

    plt = _figure()
    f = np.array(data["frequency_hz"])
    axes = list(dict.fromkeys(c["axis"] for c in data["curves"]))
    cols = min(3, len(axes))
    rows = -(-len(axes) // cols)
    fig, panels = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.2 * rows), squeeze=False,
                               sharex=True)  # fmt: skip
    band = data["tremor_band"]
    for k, axis in enumerate(axes):
        ax = panels[k // cols, k % cols]
        ax.axvspan(band["f_lo_hz"], band["f_hi_hz"], color="0.88", label="tremor 8–12 Hz")
        for c in data["curves"]:
            if c["axis"] == axis:
                ax.semilogx(f, _db(c["transfer"]), label=controller_label(c["controller"]))
        for pt in overlay or []:
            if pt.get("axis") == axis:
                ax.semilogx(pt["frequency_hz"], _db(pt["transfer"]), "ko", mfc="none")
                ax.annotate(pt["label"], (pt["frequency_hz"], _db(pt["transfer"])), fontsize=7,
                            xytext=(4, 4), textcoords="offset points")  # fmt: skip
        unit = "m/m" if axis in ("x", "y", "z") else "rad/rad"
        ax.set_title(f"base {axis} → tool {axis} [{unit}]", fontsize=9)
        ax.grid(True, which="both", alpha=0.3)
        if k % cols == 0:
            ax.set_ylabel("transfer [dB]")
        if k // cols == rows - 1:
            ax.set_xlabel("frequency [Hz]")
        if k == 0:
            ax.legend(fontsize=7)
    for k in range(len(axes), rows * cols):
        panels[k // cols, k % cols].set_visible(False)
    point = data["curves"][0]["point"].replace("_", " ") if data["curves"] else "tool"
    delay = data["curves"][0]["delay_s"] * 1e3 if data["curves"] else 0.0
    fig.suptitle(f"Disturbance transfer at the {point}, linearised loop (delay {delay:g} ms)")
    fig.tight_layout()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def plot_workspace_map(data: dict, path: str | Path) -> Path:
    """Heat maps of the worst tremor-band transfer [dB] over x, y (one column per
    controller, one row per height)."""
    from itd_pin.plots import _figure, save_figure_atomic

    plt = _figure()
    maps, zs = data["maps"], data["grid"]["z_m"]
    xs, ys = np.array(data["grid"]["x_m"]) * 1e3, np.array(data["grid"]["y_m"]) * 1e3
    fig, axs = plt.subplots(len(zs), len(maps), figsize=(4.6 * len(maps), 3.4 * len(zs)),
                            squeeze=False, constrained_layout=True)  # fmt: skip
    for ic, m in enumerate(maps):
        w = _db(np.array(m["worst_transfer"]))
        for iz, z in enumerate(zs):
            ax = axs[iz, ic]
            im = ax.pcolormesh(xs, ys, w[iz].T, shading="nearest", cmap="viridis")
            fig.colorbar(im, ax=ax, label="worst transfer [dB]")
            name = controller_label(m["controller"])
            ax.set_title(f"{name}, z {z * 1e3:+.0f} mm", fontsize=9)
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def plot_delay_study(data: dict, path: str | Path) -> Path:
    """Worst tremor-band attenuation [dB] vs delay [ms], PD and PD+FF."""
    from itd_pin.plots import _figure, save_figure_atomic

    plt = _figure()
    d = np.array(data["delay_s"]) * 1e3
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for c in data["curves"]:
        ax.plot(d, c["attenuation_db"], "o-", label=controller_label(c["controller"]))
    ax.axhline(data["target_attenuation_db"], color="k", ls=":", label="15 dB (Micron target)")
    ax.set_xlabel("base-sensor delay [ms]")
    ax.set_ylabel("worst attenuation over 8–12 Hz and axes [dB]")
    ax.grid(True, alpha=0.3)
    ax.legend()
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


__all__ = [
    "BAND_POINTS",
    "DEFAULT_DELAYS_S",
    "MICRON_ATTENUATION_DB",
    "bode",
    "delay_study",
    "plot_bode",
    "plot_delay_study",
    "plot_workspace_map",
    "workspace_map",
]
