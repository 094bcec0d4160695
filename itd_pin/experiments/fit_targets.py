"""What the numbers of ``itd-pin reproduce`` are: the published numbers the timing fit
scores (:data:`NUMBERS`), where they sit in the results (:data:`RESULT_PATHS`), and each
result's role (:func:`result_roles`: calibration, fit target, prediction or input).
:mod:`itd_pin.experiments.timing_fit` uses and re-exports them."""

from __future__ import annotations

NUMBERS = (
    ("fig4_ff", "Fig. 4 PD+FF transfer", 0.06),
    ("fig5_pd", "Fig. 5 PD transfer", 6e-3),
    ("fig5_ff", "Fig. 5 PD+FF transfer", 6.5e-5),
    ("fig8_delay", "Fig. 8 delay for 0.3 mm", 3e-3),
    ("fig9_pd_mean", "Fig. 9 PD mean error", 0.35e-3),
    ("fig9_pd_std", "Fig. 9 PD std", 0.051e-3),
    ("fig9_ff_mean", "Fig. 9 PD+FF mean error", 0.10e-3),
    ("fig9_ff_std", "Fig. 9 PD+FF std", 0.052e-3),
)
"""The published numbers the fit scores (key, label, paper's value)."""

CALIBRATION_KEY = "fig4_pd"
"""The number the slider mass is calibrated to under every structure
(:func:`~itd_pin.experiments.timing_fit.calibrate`)."""

RESULT_PATHS = {
    "fig4_pd": "fig4.pd.transfer",
    "fig4_ff": "fig4.ff.transfer",
    "fig5_pd": "fig5.pd.transfer",
    "fig5_ff": "fig5.ff.transfer",
    "fig8_delay": "fig8.max_delay_for_0p3mm_s",
    "fig9_pd_mean": "fig9.pd.mean_m",
    "fig9_pd_std": "fig9.pd.std_m",
    "fig9_ff_mean": "fig9.ff.mean_m",
    "fig9_ff_std": "fig9.ff.std_m",
}
"""Where each of the fit's numbers sits in ``itd-pin reproduce``'s ``experiments`` (dotted)."""

FITTED_PROFILES = ("paper",)
"""The profiles whose loop timing is the fit's choice (``paper.PAPER_PROFILE``); any other
profile's timing is fixed beforehand and only its slider mass is calibrated."""

ROLES = ("calibration", "fit target", "prediction", "input")
"""What a number of ``itd-pin reproduce``'s results is: ``calibration`` (a parameter, the
slider mass, was set to make it equal the paper's), ``fit target`` (the loop timing was
chosen to bring it close to the paper's), ``prediction`` (nothing was tuned against it)
or ``input`` (a setting the run was given: a swept Ω, delay or pivot height, a seed count,
a run's status)."""

INPUTS = (
    "fig6.pivot_height_m",
    "fig6.pivot.height_m",
    "fig6.pivot.model_height_m",
    "fig7.omega",
    "fig7.status",
    "fig8.delay_s",
    "fig9.pd.seeds",
    "fig9.ff.seeds",
)
"""The leaves of the results that are settings, not results (role ``input``)."""


def _leaves(tree: dict, prefix: str = "") -> list[str]:
    """Dotted paths of every leaf (a number, a list of numbers, a string) of a nested dict."""
    out = []
    for key, value in tree.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out += _leaves(value, path + ".")
        else:
            out.append(path)
    return out


def result_roles(profile_name: str, experiments: dict) -> dict[str, str]:
    """The role (:data:`ROLES`) of every number of an ``itd-pin reproduce`` result.

    The calibration target is :data:`CALIBRATION_KEY`'s number. Under a fitted profile
    (:data:`FITTED_PROFILES`) the numbers of :data:`NUMBERS` are fit targets, and so are
    the same quantities read otherwise: Fig. 9's mean error and std at the tool centre
    averaged over the noise seeds, Fig. 8's PD+FF sweep that the delay is read from.
    Everything else (Figs. 6 and 7, Fig. 8's PD sweep and its RMS and peak readings,
    Fig. 9 at the drill tip, signed, or with the other gyro σ) is a prediction.

    Args:
        profile_name: the results' profile (``"paper"``, ``"device"``, …).
        experiments: the results' ``experiments`` (its leaves are the keys returned).

    Returns:
        ``{dotted path under experiments: role}`` for every leaf.
    """
    targets: set[str] = set()
    if profile_name in FITTED_PROFILES:
        targets = {RESULT_PATHS[k] for k, _, _ in NUMBERS} | {"fig8.ff"}
        for mode in ("pd", "ff"):
            for q in ("mean_m", "std_m"):
                targets.add(f"fig9.{mode}.over_seeds.centre_unsigned_{q}.mean")

    def role(path: str) -> str:
        if path == RESULT_PATHS[CALIBRATION_KEY]:
            return "calibration"
        if path in INPUTS:
            return "input"
        return "fit target" if path in targets else "prediction"

    return {path: role(path) for path in _leaves(experiments)}


__all__ = [
    "CALIBRATION_KEY",
    "FITTED_PROFILES",
    "INPUTS",
    "NUMBERS",
    "RESULT_PATHS",
    "ROLES",
    "result_roles",
]
