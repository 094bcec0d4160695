"""Figures: legends clear of the data, words for labels, twin y-axes sharing their zero."""

from __future__ import annotations

import numpy as np
import pytest

from itd_pin import motion
from itd_pin.plots import simulation_figure
from itd_pin.simulation.loop import simulate
from itd_pin.simulation.plant import PlantConfig


@pytest.fixture(scope="module")
def short_runs(robot):
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    base = motion.sine("x", 1e-3, 12.0)
    plant = PlantConfig(chain_options={"strut_model": "lumped"}, step=1e-3)
    from itd_pin.control.controller import ControllerConfig

    return [
        simulate(robot, base, tool, ControllerConfig(feedforward=ff), None, plant, 0.15)
        for ff in ("none", "closed_form")
    ]


def _check_figure(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)  # also for a figure pyplot has closed
    canvas.draw()
    renderer = canvas.get_renderer()
    legends = 0
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is None:
            continue
        legends += 1
        box = legend.get_window_extent(renderer)
        for other in fig.axes:  # outside every data area
            assert not box.overlaps(other.get_window_extent(renderer)), legend
        for text in legend.get_texts():
            assert "_" not in text.get_text(), text.get_text()  # words, not code names
    assert legends == 2
    twins = [
        (a, b) for a in fig.axes for b in fig.axes if a is not b and a.bbox.bounds == b.bbox.bounds
    ]
    assert twins
    for a, b in twins:
        za = a.transData.transform((0.0, 0.0))[1]
        zb = b.transData.transform((0.0, 0.0))[1]
        assert za == pytest.approx(zb, abs=0.5)  # the same pixel row


def test_simulate_plot(short_runs):
    _check_figure(simulation_figure(short_runs[1]))


def test_paper_layout_figure(short_runs, tmp_path, monkeypatch):
    import itd_pin.experiments.report_figures as report_figures

    figures = []
    monkeypatch.setattr(
        report_figures, "save_figure_atomic", lambda fig, path: figures.append(fig) or path
    )
    report_figures.paper_layout(
        short_runs[0], short_runs[1], "x", tmp_path / "fig4.png", 2.0, "Fig. 4"
    )
    (fig,) = figures
    _check_figure(fig)
    labels = [
        t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()
    ]
    assert "slider inertia" in labels and np.all([lbl for lbl in labels])
