"""The prose of ``docs/REPRODUCTION.md`` (the cells, the timing model, the fit, the notes).

Private to :mod:`itd_pin.experiments.report`, which assembles the documents from these
pieces; every number comes from the results JSON.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from itd_pin.experiments import paper, timing_fit
from itd_pin.experiments._report_fit_text import FIT_COMMAND


def _db(x: float | None) -> str:
    return "—" if not x else f"{20 * math.log10(x):.1f} dB"


def _num(x, unit: str = "", scale: float = 1.0, fmt: str = ".3g") -> str:
    if x is None:
        return "—"
    return f"{x * scale:{fmt}}{unit}"


def _profiles(res: dict, other: dict | None) -> dict:
    """``{"paper": experiments or None, "device": experiments or None}`` of two result sets."""
    out: dict = {"paper": None, "device": None}
    for r in (res, other):
        if r:
            out[r.get("profile", {}).get("name", "device")] = r["experiments"]
    return out


def _fig9_cell(ex: dict, mode: str, key: str) -> tuple[str, float | None]:
    value = ex["fig9"][mode][key]
    spread = ex["fig9"][mode].get("over_seeds", {}).get(f"centre_unsigned_{key}")
    text = _num(value, " mm", 1e3, ".3f")
    if spread and spread.get("std") is not None:
        text += f" ({spread['mean'] * 1e3:.3f} ± {spread['std'] * 1e3:.3f})"
    return text, value


def _rows(ex: dict | None) -> list[tuple[str, float | None]]:
    """The cells of one profile's column, with the value each distance is taken of."""
    if ex is None:
        return [("—", None)] * len(ROW_PATHS)
    cells = []
    for fig in ("fig4", "fig5"):
        for mode in ("pd", "ff"):
            v = ex[fig][mode]["transfer"]
            cells.append((f"{_num(v)} ({_db(v)})", v))
    for mode in ("pd", "ff"):
        v = ex["fig6"][mode]["transfer"]
        cells.append((f"{_num(v)} ({_db(v)})", None))
    cells.append((_num(ex["fig6"]["coriolis_centripetal_over_inertial"], fmt=".2f"), None))
    with_normal = ex["fig6"].get("coriolis_centripetal_normal_over_inertial")
    cells.append((_num(with_normal, fmt=".2f"), None))
    f7 = ex["fig7"]
    below = all(
        a is not None and b is not None and b < a for a, b in zip(f7["pd"], f7["ff"], strict=True)
    )
    cells.append(
        (
            f"PD {_monotone(f7['pd'])}, FF {_monotone(f7['ff'])}; FF below PD:"
            f" {'yes' if below else 'no'}",
            None,
        )
    )
    f8 = ex["fig8"]
    text = _num(f8["max_delay_for_0p3mm_s"], " ms", 1e3, ".2f")
    rms = f8.get("max_delay_for_0p3mm_rms_s")
    if rms is not None:
        text += f" (RMS reading {rms * 1e3:.2f} ms)"
    cells.append((text, f8["max_delay_for_0p3mm_s"]))
    for mode in ("pd", "ff"):
        for key in ("mean_m", "std_m"):
            cells.append(_fig9_cell(ex, mode, key))
    return cells


def _distance(value: float | None, ref: float | None) -> str:
    if value is None or ref is None or not value > 0:
        return "—"
    return f"{20 * math.log10(value / ref):+.1f} dB"


def _monotone(values) -> str:
    vals = [v for v in values if v is not None]
    if len(vals) < len(values):
        return (
            "falls where it runs"
            if all(a > b for a, b in itertools.pairwise(vals))
            else "not monotone"
        )
    return "falls" if all(a > b for a, b in itertools.pairwise(vals)) else "not monotone"


TIMING_MODEL = r"""## Timing model (the derivation behind `itd_pin.experiments.timing`)

Linearise about the home pose with the base translating along x, `x_B = A e^{jωt}`,
no rotation. `u` is the tool-in-base displacement (tool space, base axes),
`q = J u` (eq. 7 at home), `u_d = −x_B` the reference that holds the tool still and
`ε = x_B + u = u − u_d` the tool's error in the world. `s = jω`, `D_x = e^{−sτ_x}`.

* **Plant** (lumped, the controller's own model): `F = M_q J ü + J⁻ᵀ M_T a_B + G(u)`,
  with `M_q = J⁻ᵀ M_T J⁻¹ + M_s`, `M_s = diag(m_s + m_strut/2)` (eq. 19). The sliders
  move along the base z only, so a base translation drags the tool platform
  (`J⁻ᵀ M_T a_B`) but not the sliders.
* **Controller**: `F = M_q [Ω²(q_d^m − q) + 2Ω(q̇_d^m − q̇)] + D_f F_FF + G(D_g u_d)`,
  `q_d^m = J D_r u_d`. The ideal feed-forward is `F_FF = M_s J ü_d` (with `a_B = −ü_d`
  and `M_q J − J⁻ᵀ M_T = M_s J`).
* **Subtracting** and dropping `G′ε` against `M_q Ω²`:

  `ε / x_B = T (1 − D_r) + μ S (1 − D_f) + γ (1 − D_g) / (s + Ω)²`,

  `S = s²/(s + Ω)²`, `T = 1 − S`, `μ = [J⁻¹ M_q⁻¹ M_s J]_xx` the sliders' share of the
  moving mass (`slider_share`), `γ = [J⁻¹ M_q⁻¹ ∂G/∂u_x]_x` the gravity stiffness
  (`gravity_stiffness`, [1/s²]). PD only has no feed-forward: `1 − D_f → 1`.
* **Zero-order hold**: every held force lags by half a sample (`τ_f`, `τ_g` grow by
  `T_s/2` unless `hold="compensated"`), and inside the loop the PD force lags too:
  `S = s² / (s² + (2Ωs + Ω²) e^{−s T_s/2})` (`sensitivity`, `path_lags`).

What follows from it (each tested against `simulate()` within 15 %, `tests/experiments/test_timing.py`):

1. **PD transfer** (undelayed reference, exact gravity): `μ ω²/(ω² + Ω²)`
   (`pd_transfer`). At Ω = 60 1/s that is 0.61 μ at 12 Hz and 0.0109 μ at 1 Hz: the
   Fig. 5 / Fig. 4 PD ratio is 0.018 whatever μ (the paper: 0.020); with a 1 ms late
   reference it is larger (the floor below adds at 1 Hz).
2. **Reference-delay floor**: `|T (1 − D_r)| ≈ ω τ_r` below the servo's bandwidth, an
   error `A ω τ_r` that no feed-forward removes (`reference_delay_floor`): 0.13 mm for
   20 mm at 1 Hz and τ_r = 1 ms, a transfer factor of 6.3e-3, the paper's PD level.
3. **Feed-forward lag**: `μ S (1 − D_f) = PD · (1 − e^{−jωτ_f})`, so `FF ≈ PD · ω τ_f`
   (`feedforward_lag`). The paper's FF/PD ratios, 0.2 at 12 Hz and 0.011 at 1 Hz, read
   as τ_f ≈ 2.7 ms and 1.7 ms.
4. **Gravity residual**: a gravity compensation fed with a pose τ_g old leaves
   `A |γ| ω τ_g / (ω² + Ω²)` (`gravity_residual`). At 1 Hz this exceeds the feed-forward
   lag's `μ S ω τ_f` for equal lags (here γ ≈ −120 1/s² against μ ω² ≈ 14 1/s² at 1 Hz): it
   sets Fig. 5's PD+FF whenever gravity rides a late or held path.
"""


REPRODUCE_COMMANDS = (
    "itd-pin reproduce --profile device --out docs/reproduction/device",
    "itd-pin reproduce --profile paper --out docs/reproduction"
    " --compare docs/reproduction/device/results.json"
    " --fit-results docs/reproduction/fit.json --report docs/REPRODUCTION.md",
)
"""``make reproduction``: both profiles, the paper's with the device column and the fit."""


def _mm(x) -> str:
    return _num(x, " mm", 1e3, ".3f")


def _profile_line(p: dict, quick: bool | None = None) -> str:
    prof = paper.Profile(**p)
    return f"**{prof.name}**: {prof.describe()}; slider mass {prof.slider_mass * 1e3:.0f} g"


ROW_PATHS = (
    "fig4.pd.transfer",
    "fig4.ff.transfer",
    "fig5.pd.transfer",
    "fig5.ff.transfer",
    "fig6.pd.transfer",
    "fig6.ff.transfer",
    "fig6.coriolis_centripetal_over_inertial",
    "fig6.coriolis_centripetal_normal_over_inertial",
    "fig7.ff",
    "fig8.max_delay_for_0p3mm_s",
    "fig9.pd.mean_m",
    "fig9.pd.std_m",
    "fig9.ff.mean_m",
    "fig9.ff.std_m",
)
"""The results each row of :func:`results_table` shows (dotted paths under ``experiments``;
their roles are the results' ``roles``)."""


def _roles_paragraph(res: dict, other: dict | None) -> list[str]:
    """What each profile's numbers are (the table's role columns), from the results' roles."""
    labels = {timing_fit.RESULT_PATHS[k]: lab for k, lab, _ in timing_fit.NUMBERS}
    labels.update(
        {
            "fig4.pd.transfer": "Fig. 4 PD transfer",
            "fig6.pd.transfer": "Fig. 6 PD",
            "fig6.ff.transfer": "Fig. 6 PD+FF",
            "fig6.coriolis_centripetal_over_inertial": "Fig. 6's force ratio",
            "fig6.coriolis_centripetal_normal_over_inertial": "the same with the normal term",
            "fig7.ff": "Fig. 7",
        }
    )
    lines = [
        "What each number is (the table's role columns; `roles` in each `results.json`, every"
        " leaf of its `experiments`): `calibration` (the slider mass was set to make it the"
        " paper's), `fit target` (the loop timing was chosen to bring it close to the paper's),"
        " `prediction` (nothing was tuned against it).",
        "",
    ]
    for r in (res, other):
        if not r or "roles" not in r:
            continue
        name = r["profile"]["name"]
        by_role: dict = {}
        for path in ROW_PATHS:
            by_role.setdefault(r["roles"].get(path), []).append(labels[path])
        cal, fitted = by_role.get("calibration", []), by_role.get("fit target", [])
        pred = by_role.get("prediction", [])
        text = f"* **{name}**: calibrated to {', '.join(cal)};"
        if fitted:
            text += (
                f" its timing fitted (`{FIT_COMMAND}`) against {', '.join(fitted)};"
                f" predictions: {', '.join(pred)}. The leave-one-out below says how far the"
                " fit predicts a number it did not see."
            )
        else:
            text += " its timing fixed beforehand; every other number a prediction."
        lines.append(text)
    return [*lines, ""]


def _fig9_distance(f9: dict) -> float:
    """RMS distance [dB] of Fig. 9's four numbers (seed 0) to the paper's."""
    pp = paper.PAPER["fig9"]
    d = [
        20 * math.log10(f9[m][k] / pp[m][k])
        for m in ("pd", "ff")
        for k in ("mean_m", "std_m")
        if f9[m].get(k)
    ]
    return float(np.sqrt(np.mean(np.square(d)))) if d else float("nan")


def _fig6_note(f6: dict) -> str:
    """Fig. 6's note: the force ratio in both conventions, at the base origin and the pivots."""
    piv = f6.get("pivot", {})
    h0 = f6.get("pivot_height_m")
    where = "the base origin" if h0 is None else f"{h0 * 1e3:g} mm above the slider joints"
    with_normal = f6.get("coriolis_centripetal_normal_over_inertial")
    text = (
        "* **Fig. 6** the force on actuator 1 in two conventions, for the rotation about"
        f" {where}: (Coriolis + centripetal) / inertial, the paper's eqs. (9)–(11),"
        f" {_num(f6['coriolis_centripetal_over_inertial'], fmt='.2f')}"
        + (
            "; counting the struts' normal acceleration (eq. 15, quadratic in the rate too) as a"
            f" velocity force, {_num(with_normal, fmt='.2f')}"
            if with_normal is not None
            else ""
        )
        + " (paper: same order)."
    )
    if piv.get("model_ratio"):
        band = piv.get("same_order_band_m")
        ratios = zip(piv["height_m"], piv["ratio"], piv.get("ratio_with_normal", []), strict=False)
        sims = ", ".join(f"{h * 1e3:g} mm: {_num(r, fmt='.3g')} / {_num(n, fmt='.3g')}"
                         for h, r, n in ratios)  # fmt: skip
        pole = round(piv["pole_height_m"] * 1e3, 1) + 0.0
        text += (
            " To first order the ratio is θ₀ (√3/2) |c_V(h)/c_I(h)| with the pivot height h"
            " (`itd_pin.experiments.rotation`; derivation in its docstring): c_I linear in h, c_V"
            " linear without the normal term and quadratic with it (the strut's relative"
            " velocity is linear in h, its normal acceleration goes with its square). Without"
            " it the ratio is a small multiple of θ₀ except near the pole where the inertial"
            f' force on that actuator vanishes, h = {pole:.1f} mm: the paper\'s "same order"'
            " (ratio ≥ 0.3) holds only for "
            + (
                f"pivots {band[0] * 1e3:.1f} … {band[1] * 1e3:.1f} mm above the slider joints"
                if band
                else "no pivot height"
            )
            + "."
        )
        unit = [h for h in piv.get("unit_ratio_heights_with_normal_m") or [] if abs(h) > 0.05]
        if unit:
            text += (
                " With it the first-order ratio grows with the pivot's distance from the pole"
                " and reaches 1 at h = "
                + " and ".join(f"{h * 1e3:+.0f} mm" for h in unit)
                + " (and beside the pole)."
            )
        model = piv.get("model_at_simulated_with_normal") or []
        sim_n = piv.get("ratio_with_normal") or []
        far = [
            (h, m, r)
            for h, m, r in zip(piv["height_m"], model, sim_n, strict=False)
            if r and abs(h) >= 0.3
        ]
        if far:
            text += (
                " Simulated that far out it stays lower ("
                + ", ".join(f"{h * 1e3:+.0f} mm: {r:.2f} against {m:.2f}" for h, m, r in far)
                + "): the base then moves h θ₀ ≈"
                f" {max(abs(h) for h, _, _ in far) * paper.STIMULI['fig6'][1] * 1e3:.0f} mm at"
                " the sliders, and the first-order model, linearised at the home pose, no"
                " longer holds."
            )
        text += (
            " Simulated (h above the slider joints: without / with the normal term):"
            f" {sims} (`fig6_pivot.png`, both curves). Neither the paper's axis height nor"
            " which of the two conventions its Fig. 6 counts is published."
        )
    return text


def _fig7_note(f7: dict) -> str:
    """Fig. 7's note: the PD+FF error against Ω, simulated and from the timing model."""
    failed7 = [w for w, st in zip(f7["omega"], f7["status"][::2], strict=True) if st != "ok"]
    model = f7.get("ff_model")
    txt = (
        f"* **Fig. 7** ({'; '.join(f'Ω = {w:g} failed' for w in failed7) or 'every Ω ran'})."
        " PD+FF error against Ω, simulated: " + ", ".join(_mm(v) for v in f7["ff"])
    )
    if model:
        monotone = _monotone(f7["ff"]) == "falls"
        txt += "; the timing model (`fig7_model`): " + ", ".join(_mm(v) for v in model) + "."
        if monotone:
            txt += (
                " With the reference undelayed the residual is the feed-forward's lag and the"
                " hold, μ |S| ω τ_f and |γ| ω τ_g / (ω² + Ω²), both falling as 1/Ω²."
            )
        else:
            w_min = f7["omega"][int(np.argmin(model))]
            txt += (
                " Not monotone, in the model as in the simulation: the residual is the late"
                " reference's A ω τ_r T (nearly constant in Ω: |T| falls from 1.15 at Ω = 10 to"
                " 1.01 at 60) plus the gravity residual γ ω τ_g A / (jω + Ω)², which falls as"
                " 1/Ω² but turns in phase with Ω. Near the model's minimum (Ω ="
                f" {w_min:g} 1/s) it is partly in anti-phase with the reference term and cancels"
                " part of it; at the lowest Ω it is large and adds. The inertial lag μ S ω τ_f is"
                " an order smaller. The model is linear; at low Ω the 20 mm run is not, hence"
                " the model's larger dip."
            )
    return txt


def _fig9_note(f9: dict) -> str:
    """Fig. 9's note: the circle's errors over the noise seeds and the gyro-σ reading."""
    o = {m: f9[m].get("over_seeds", {}) for m in ("pd", "ff")}

    def stat(m, key):
        v = o[m].get(key)
        if not v or v.get("mean") is None:
            return "—"
        std = "" if v.get("std") is None else f" ± {v['std'] * 1e3:.3f}"
        return f"{v['mean'] * 1e3:.3f}{std} mm"

    seeds = f9["pd"].get("seeds", 1)
    mrad = f9.get("gyro_0p17_mrad_s")
    return (
        f"* **Fig. 9** over {seeds} noise seeds (mean ± std): mean distance from the circle at"
        f" the tool centre PD {stat('pd', 'centre_unsigned_mean_m')}, PD+FF"
        f" {stat('ff', 'centre_unsigned_mean_m')}; signed (radius error, outside > 0) PD"
        f" {stat('pd', 'centre_signed_mean_m')}, PD+FF {stat('ff', 'centre_signed_mean_m')};"
        f" at the drill tip ({paper.RobotParams.itd2().drill_length * 1e3:.0f} mm below)"
        f" unsigned PD {stat('pd', 'tip_unsigned_mean_m')}, PD+FF"
        f" {stat('ff', 'tip_unsigned_mean_m')}, signed PD {stat('pd', 'tip_signed_mean_m')},"
        f' PD+FF {stat("ff", "tip_signed_mean_m")}. The paper\'s "mean pose error" is read as'
        " the unsigned distance at the tool centre. Its rotational σ is read as printed,"
        " 0.17 rad/s"
        + (
            f"; with 0.17 mrad/s (seed 0) the means would be PD {_mm(mrad['pd']['mean_m'])}"
            f" and PD+FF {_mm(mrad['ff']['mean_m'])}, the stds {_mm(mrad['pd']['std_m'])} and"
            f" {_mm(mrad['ff']['std_m'])}: RMS distance to the paper's four numbers"
            f" {_fig9_distance(mrad):.1f} dB against {_fig9_distance(f9):.1f} dB as printed, so"
            f" the report uses the {'printed' if _fig9_distance(f9) <= _fig9_distance(mrad) else 'printed (although the mrad/s reading is closer here)'}"
            " reading."
            if mrad
            else "."
        )
        + f" The circle ({paper.CHOICES['fig9_radius_m'] * 1e3:g} mm at"
        f" {paper.CHOICES['fig9_speed_m_s']:g} m/s) and the base motion"
        f" ({paper.CHOICES['fig9_base_motion']}) are our choices: the paper gives neither."
    )


def _notes(ex: dict, name: str) -> list[str]:
    """The "where we differ" bullets of one profile, one per figure."""
    f4, f5, f6, f7, f8, f9 = (ex[f"fig{k}"] for k in range(4, 10))
    out = [
        f"* **Fig. 4** PD-only is the calibration target ({_num(f4['pd']['transfer'])} vs 0.3)."
        f" PD+FF {_num(f4['ff']['transfer'])} against 0.06: at 12 Hz the feed-forward's lag"
        " sets it (FF ≈ PD · ω τ_f, plus A ω τ_r if the reference is late).",
        f"* **Fig. 5** PD {_num(f5['pd']['transfer'])} vs 6e-3; PD+FF"
        f" {_num(f5['ff']['transfer'])} vs 6.5e-5."
        + (
            " With the reference one sample late, A ω τ_r ≈ 0.13 mm (6e-3) bounds both controllers."
            if name == "device"
            else " The reference is undelayed, so the feed-forward's lag and the large-signal"
            " non-linearity (20 mm) are what remains; the paper warns its −84 dB is at the"
            " limit of its numerics."
        ),
        _fig6_note(f6),
    ]
    out.append(_fig7_note(f7))
    out.append(
        f"* **Fig. 8** largest delay for 0.3 mm with feed-forward:"
        f" {_num(f8['max_delay_for_0p3mm_s'], ' ms', 1e3, '.2f')} reading the error amplitude,"
        f" {_num(f8.get('max_delay_for_0p3mm_peak_s'), ' ms', 1e3, '.2f')} reading its peak,"
        f" {_num(f8.get('max_delay_for_0p3mm_rms_s'), ' ms', 1e3, '.2f')} reading its RMS"
        " (paper ≈ 3 ms). The delay swept is the sensor's, on every path: the late reference"
        " alone gives A ω τ = 0.3 mm at τ ≈ 2.4 ms (amplitude) or 3.4 ms (RMS)."
    )
    out.append(_fig9_note(f9))
    return out
