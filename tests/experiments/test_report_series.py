"""Which runs the reproduction's figures draw (issue 23: ``fig9.png`` drew the other gyro-σ
reading, not the one the report prints)."""

from __future__ import annotations

from itd_pin.experiments import paper, report


def test_figures_draw_the_headline_runs_only(monkeypatch):
    """Time series are kept for the headline run of each figure only: Fig. 9's seed 0 at
    the printed σ (0.17 rad/s), not its other seeds nor its 0.17 mrad/s reading, so the
    figure's (experiment, feed-forward) key is that run's."""
    kept = []

    def fake_run_cases(cases, executor="process", keep_series=False):
        kept.extend(c for c in cases if keep_series)
        return [{"case": c, "result": object() if keep_series else None} for c in cases]

    monkeypatch.setattr(paper, "run_cases", fake_run_cases)
    cases = paper.experiment_cases(quick=True, prof="paper")
    flat = [c for cs in cases.values() for c in cs]
    report._run_all(flat, "serial")
    fig9 = [c for c in kept if c["experiment"] == "fig9"]
    assert [c["ff"] for c in fig9] == ["none", "closed_form"]
    assert all("gyro_noise" not in c and "seed" not in c for c in fig9)
    assert any("gyro_noise" in c for c in flat)  # the other reading exists, but is not drawn
