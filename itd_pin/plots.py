"""Figures (matplotlib, headless Agg backend), written atomically."""

from __future__ import annotations

import io
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from itd_pin._io import write_bytes_atomic
from itd_pin.motion import AXES

if TYPE_CHECKING:
    from collections.abc import Sequence

    import matplotlib.artist
    import matplotlib.axes
    import matplotlib.figure

    from itd_pin.simulation.result import SimulationResult


def _figure():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def save_figure_atomic(fig: matplotlib.figure.Figure, path: str | Path) -> Path:
    """Save a matplotlib figure to ``path`` atomically (format from the extension; see
    :func:`itd_pin._io.write_bytes_atomic`: staged inside an ``OutputSet``)."""
    buf = io.BytesIO()
    fmt = Path(path).suffix.lower().lstrip(".") or "png"
    fig.savefig(buf, format=fmt, dpi=120, bbox_inches="tight")
    return write_bytes_atomic(path, buf.getvalue())


FORCE_LABELS = {
    "gravity": "gravity",
    "tool_inertial": "tool inertia",
    "slider_inertial": "slider inertia",
    "normal": "normal (strut turning)",
    "centripetal": "centripetal",
    "coriolis": "Coriolis",
}
"""Words for the feed-forward force components (their code names are not labels)."""


def force_label(name: str) -> str:
    """The legend label of a force component."""
    return FORCE_LABELS.get(name, name.replace("_", " "))


def align_zeros(*axes: matplotlib.axes.Axes) -> None:
    """Make each axis symmetric about zero, so that twin y-axes share their zero line."""
    for ax in axes:
        lo, hi = ax.get_ylim()
        m = max(abs(lo), abs(hi)) or 1.0
        ax.set_ylim(-m, m)


def legend_outside(
    ax: matplotlib.axes.Axes,
    handles: Sequence[matplotlib.artist.Artist] | None = None,
    labels: Sequence[str] | None = None,
) -> None:
    """A legend to the right of ``ax``, clear of the data (``savefig(bbox_inches="tight")``
    keeps it in the picture)."""
    kw = {"loc": "upper left", "bbox_to_anchor": (1.12, 1.0), "fontsize": 8, "borderaxespad": 0}
    if handles is None:
        ax.legend(**kw)
    else:
        ax.legend(handles, labels, **kw)


def base_signal(result: SimulationResult, k: int) -> np.ndarray:
    """The base's displacement on axis ``k`` (0–2: [m]; 3–5: rotation-vector [rad]) from its
    first recorded pose."""
    if k >= 3:
        import pinocchio as pin

        b0 = result.base_in_world[0, :3, :3]
        return np.array([pin.log3(b0.T @ b[:3, :3])[k - 3] for b in result.base_in_world])
    return result.base_in_world[:, k, 3] - result.base_in_world[0, k, 3]


def plot_simulation(
    result: SimulationResult, path: str | Path, actuator: int = 0, title: str | None = None
) -> Path:
    """The paper's layout: (a) base stimulus and tool response, (b) feed-forward force
    on one actuator with its components; written to ``path`` atomically."""
    plt = _figure()
    fig = simulation_figure(result, actuator, title)
    out = save_figure_atomic(fig, path)
    plt.close(fig)
    return out


def simulation_figure(
    result: SimulationResult, actuator: int = 0, title: str | None = None
) -> matplotlib.figure.Figure:
    """The figure of :func:`plot_simulation` (a matplotlib ``Figure``; legends outside the
    axes, twin axes sharing their zero)."""
    plt = _figure()
    stim = result.settings.get("stimulus") or {}
    axis = stim.get("axis", "x")
    k = AXES.index(axis)
    rotational = k >= 3
    scale, unit = (np.degrees(1.0), "deg") if rotational else (1e3, "mm")
    fig, (ax_a, ax_b) = plt.subplots(2, 1, figsize=(8, 6.5), sharex=True)
    t = result.time
    base_sig = base_signal(result, k)
    ax_a.plot(t, base_sig * scale, "k-", label=f"base {axis}")
    ax_a.set_ylabel(f"base {axis} [{unit}]")
    ax_r = ax_a.twinx()
    ax_r.plot(
        t,
        result.tool_error[:, k] * scale * (1e3 if not rotational else 1.0),
        "C3:",
        label=f"tool error {axis}",
    )
    ax_r.set_ylabel(f"tool error {axis} [{'µm' if not rotational else unit}]")
    ff = result.settings.get("feedforward", "?")
    ax_a.set_title(title or f"(a) stimulus and tool response (feed-forward: {ff})")
    align_zeros(ax_a, ax_r)
    lines = ax_a.get_lines() + ax_r.get_lines()
    legend_outside(ax_a, lines, [ln.get_label() for ln in lines])
    ax_b.plot(t, result.force_ff[:, actuator], "k-", label="feed-forward total")
    for name, comp in result.ff_components.items():
        if np.abs(comp[:, actuator]).max() > 0:
            ax_b.plot(t, comp[:, actuator], "--", label=force_label(name), linewidth=1)
    ax_b.set_xlabel("time [s]")
    ax_b.set_ylabel(f"force on actuator {actuator + 1} [N]")
    ax_b.set_title("(b) feed-forward force and its components")
    legend_outside(ax_b)
    fig.tight_layout()
    return fig
