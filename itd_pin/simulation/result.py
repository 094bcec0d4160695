"""The result of a closed-loop run: :class:`SimulationResult` (time series, metrics,
the actuators against their limits, .npz/.csv files) and the limit and unit helpers
its reports use (:func:`actuator_units`, :func:`format_limit`).

:func:`~itd_pin.simulation.loop.simulate` builds it; every name here is importable from
:mod:`itd_pin.simulation.loop` too.
"""

from __future__ import annotations

import copy
import io
import json
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from itd_pin._io import open_atomic
from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain
from itd_pin.model.limits import ActuatorLimits
from itd_pin.motion import AXES, CirclePath
from itd_pin.simulation.plant_config import actuator_kinds


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time series of a closed-loop run, sampled at the controller's rate.

    Attributes:
        time: (n,) [s].
        tool_in_world, tool_desired, base_in_world: (n, 4, 4) poses.
        tool_error: (n, 6) tool pose error in the world: position [m], rotation vector [rad]
            (the metrics use the chain's task axes, ``settings["task_axes"]``; all six
            when absent).
        actuator_q, actuator_qd: (n, n_a) true positions [m or rad] and velocities
            [m/s or rad/s] of the actuated joints (``slider_q``, ``slider_qd``: their old
            names; the saved files keep those keys).
        q_d: (n, n_a) [m or rad] references.
        force, force_pd, force_ff: (n, n_a) [N or N m] actuator forces held from each
            sample on.
        ff_components: ``{name: (n, n_a)}`` feed-forward parts (closed form models).
        closure_residual: (n,) [m].
        settings: what was simulated (JSON-serialisable).
        status: ``"ok"`` or why the run stopped.
        q: (n, nq) the plant's configurations (for the viewer; not saved in files).
        full_rate: for a run recorded at a decimation (``simulate(record_every=K)``,
            ``settings["record_every"]``): the full-rate signal's ``metrics`` (what
            :meth:`metrics` returns at the default ``settle``) and ``saturated_fraction``;
            ``None`` when every sample is recorded.
    """

    time: np.ndarray
    tool_in_world: np.ndarray
    tool_desired: np.ndarray
    base_in_world: np.ndarray
    tool_error: np.ndarray
    actuator_q: np.ndarray
    actuator_qd: np.ndarray
    q_d: np.ndarray
    force: np.ndarray
    force_pd: np.ndarray
    force_ff: np.ndarray
    ff_components: dict
    closure_residual: np.ndarray
    settings: dict = field(default_factory=dict)
    status: str = "ok"
    q: np.ndarray | None = None
    full_rate: dict | None = None

    @property
    def slider_q(self) -> np.ndarray:
        """``actuator_q`` (deprecated name: a DeprecationWarning says so)."""
        _renamed("SimulationResult.slider_q", "actuator_q")
        return self.actuator_q

    @property
    def slider_qd(self) -> np.ndarray:
        """``actuator_qd`` (deprecated name: a DeprecationWarning says so)."""
        _renamed("SimulationResult.slider_qd", "actuator_qd")
        return self.actuator_qd

    @property
    def tool_target(self) -> np.ndarray:
        """(n, 4, 4) the desired tool poses (``tool_desired``)."""
        return self.tool_desired

    @property
    def task_axes(self) -> tuple[str, ...]:
        """The tool components the actuators control (names from ``AXES``)."""
        return tuple(self.settings.get("task_axes", AXES))

    def _task_columns(self, rotational: bool) -> list[int]:
        axes = self.task_axes
        return [k for k, a in enumerate(AXES) if a in axes and (k >= 3) == rotational]

    # ------------------------------------------------------------ metrics
    def steady(self, settle: float | None = None) -> np.ndarray:
        """Mask of the samples after the transient (``settle`` [s]; default: the
        settings' value, else the first third of the run)."""
        if settle is None:
            settle = self.settings.get("settle_s", self.time[-1] / 3.0)
        mask = self.time >= settle
        if not np.any(mask):
            raise InvalidInputError(
                "settle", f"{settle} s leaves no sample (the run ends at {self.time[-1]:g} s)"
            )
        return mask

    def error_amplitude(self, axis: str, frequency: float, settle: float | None = None) -> float:
        """Amplitude of the tool error on ``axis`` at ``frequency`` [Hz] (least-squares sine fit).

        Units: [m] for x, y, z; [rad] for rx, ry, rz.
        """
        if axis not in AXES:
            raise InvalidInputError("axis", f"expected one of {AXES}, got {axis!r}")
        if not (isinstance(frequency, (int, float)) and np.isfinite(frequency) and frequency > 0):
            raise InvalidInputError(
                "frequency", f"must be a finite number > 0 Hz, got {frequency!r}"
            )
        mask = self.steady(settle)
        t = self.time[mask]
        y = self.tool_error[mask, AXES.index(axis)]
        if t.size < 4:
            raise InvalidInputError(
                "settle",
                f"{t.size} samples after the transient (from {self.time[mask][0]:g} s of a "
                f"{self.time[-1]:g} s run) are too few to fit a sine; lengthen the run",
            )
        w = 2 * np.pi * frequency
        basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
        coef = np.linalg.lstsq(basis, y, rcond=None)[0]
        return float(np.hypot(coef[0], coef[1]))

    def transfer(self, settle: float | None = None) -> dict[str, float | None]:
        """Steady-state transfer factor per axis at the stimulus frequency.

        Tool error amplitude on each axis divided by the stimulus amplitude
        (amplitude ratios, not dB); ``None`` for every axis when the base motion
        is not a single sinusoid.
        """
        stim = self.settings.get("stimulus")
        if not stim:
            return dict.fromkeys(AXES)
        return {
            axis: self.error_amplitude(axis, stim["frequency"], settle) / abs(stim["amplitude"])
            for axis in AXES
        }

    def transfer_factor(self, settle: float | None = None) -> float:
        """The transfer factor on the stimulus' own axis."""
        stim = self.settings.get("stimulus")
        if not stim:
            raise InvalidInputError("stimulus", "the base motion is not a single sinusoid")
        return self.transfer(settle)[stim["axis"]]

    def _error(self, settle, rotational: bool) -> np.ndarray:
        """Tool error after the transient on the controlled position or rotation axes."""
        e = self.tool_error[self.steady(settle)]
        cols = self._task_columns(rotational)
        if len(cols) == 3:  # all of them (the ITD II, any 6-DOF robot)
            return e[:, 3:] if rotational else e[:, :3]
        return e[:, cols]

    def rms_m(self, settle: float | None = None) -> float:
        """[m] RMS of the tool position error norm (controlled axes) after the transient."""
        e = self._error(settle, False)
        return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))

    def max_m(self, settle: float | None = None) -> float:
        """[m] largest tool position error norm (controlled axes) after the transient."""
        return float(np.linalg.norm(self._error(settle, False), axis=1).max())

    def rms_rad(self, settle: float | None = None) -> float | None:
        """[rad] RMS of the tool orientation error angle (controlled axes) after the
        transient; ``None`` when the chain controls no rotation (a Delta, a five-bar)."""
        if not self._task_columns(True):
            return None
        e = self._error(settle, True)
        return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))

    def circle_error(self, settle: float | None = None) -> tuple[float, float]:
        """Circle test: mean and standard deviation [m] of the radial error of the tool path.

        Raises:
            InvalidInputError: the desired tool motion was not a circle.
        """
        spec = self.settings.get("circle")
        if not spec:
            raise InvalidInputError("tool", "the desired tool motion was not a CirclePath")
        path = CirclePath(np.array(spec["start"]), spec["radius"], spec["speed"], spec["ramp"])
        err = path.radial_error(self.tool_in_world[self.steady(settle), :3, 3])
        return float(err.mean()), float(err.std())

    def limits(self) -> dict:
        """The actuators against their limits over every sample of the run.

        Returns:
            ``max_force`` (peak ``|force|`` applied, every actuator), ``force_limit``,
            ``max_speed`` (peak ``|actuator speed|``), ``speed_limit``,
            ``position_margin`` (smallest distance of an actuator to an end of its position
            range; negative: outside; ``None`` without position limits) and ``violated``
            (the limits exceeded: a sorted list of ``"force"``, ``"speed"``, ``"stroke"``
            (the position range); empty when none), in the actuators' own units: [N],
            [m/s], [m] prismatic, [N m], [rad/s], [rad] revolute. The same values under the
            names this dict had first (``max_force_N``, ``force_limit_N``,
            ``max_speed_m_s``, ``speed_limit_m_s``, ``stroke_margin_m``; their units are the
            prismatic ones' names only) are kept beside them for the files and scripts that
            read them. A limit is one number when every actuator has the same, else a list
            (``None``: no limit). Limits are the plant chain's
            (``settings["actuator_limits"]``: the ITD II's ``RobotParams``, a URDF's
            ``<limit effort velocity lower upper>``).
        """
        lim = self.settings.get("actuator_limits")
        if not lim:
            raise InvalidInputError("settings", "this result has no actuator limits recorded")
        lo = _limit_array(lim["stroke_min_m"], -np.inf)
        hi = _limit_array(lim["stroke_max_m"], np.inf)
        max_force = float(np.abs(self.force).max())
        max_speed = float(np.abs(self.actuator_qd).max())
        margin = float(np.minimum(self.actuator_q - lo, hi - self.actuator_q).min())
        violated = []
        peak_force = np.abs(self.force).max(axis=0)
        if np.any(peak_force > _limit_array(lim["force_N"], np.inf) * (1 + 1e-12)):
            violated.append("force")
        if np.any(np.abs(self.actuator_qd).max(axis=0) > _limit_array(lim["speed_m_s"], np.inf)):
            violated.append("speed")
        if margin < 0:
            violated.append("stroke")
        out = {
            "max_force": max_force,
            "force_limit": _limit_value(lim["force_N"]),
            "max_speed": max_speed,
            "speed_limit": _limit_value(lim["speed_m_s"]),
            "position_margin": margin if np.isfinite(margin) else None,
        }
        return {
            **{old: out[new] for old, new in LIMIT_ALIASES.items()},
            "violated": sorted(violated),
            **out,
        }

    def saturated_fraction(self) -> float:
        """Share of the samples in which some commanded force (PD + FF) was clipped
        (every sample of the run, also when only some are recorded: ``full_rate``)."""
        if self.full_rate is not None:
            return self.full_rate["saturated_fraction"]
        if not self.settings.get("saturate"):
            return 0.0
        clipped = np.abs(self.force_pd + self.force_ff - self.force) > 1e-12
        return float(np.mean(np.any(clipped, axis=1)))

    def metrics(self, settle: float | None = None) -> dict:
        """The JSON metrics of ``itd-pin simulate --json`` (at the default ``settle``, of
        every sample of the run, also when only some are recorded: ``full_rate``)."""
        if self.full_rate is not None and settle is None:
            return copy.deepcopy(self.full_rate["metrics"])
        out = {
            "transfer": self.transfer(settle),
            "rms_m": self.rms_m(settle),
            "max_m": self.max_m(settle),
            "rms_rad": self.rms_rad(settle),
        }
        if "task_axes" in self.settings:
            out["task_axes"] = list(self.task_axes)
            out["max_closure_residual_m"] = float(self.closure_residual.max())
        if self.settings.get("actuator_limits"):
            out["limits"] = self.limits()
        if self.settings.get("circle"):
            mean, std = self.circle_error(settle)
            out["circle"] = {"mean_m": mean, "std_m": std}
        return out

    # ---------------------------------------------------------- save/load
    _ARRAYS = (
        "time",
        "tool_in_world",
        "tool_desired",
        "base_in_world",
        "tool_error",
        "actuator_q",
        "actuator_qd",
        "q_d",
        "force",
        "force_pd",
        "force_ff",
        "closure_residual",
    )

    def save_npz(self, path: str | Path) -> Path:
        """Write every series and the settings to ``path`` (.npz), atomically: streamed to a
        temporary file beside it (each array compressed into the archive as it is written,
        no copy of the file in memory), which replaces ``path`` at the end (on a failure or
        Ctrl-C it is removed, an existing ``path`` left as it was)."""
        arrays = {_NPZ_KEYS.get(name, name): getattr(self, name) for name in self._ARRAYS}
        arrays.update({f"ff_{k}": v for k, v in self.ff_components.items()})
        meta = {"settings": self.settings, "status": self.status}
        out = open_atomic(Path(path))
        with out as fh:
            np.savez_compressed(fh, meta=np.array(json.dumps(meta)), **arrays)
        return out.target

    @classmethod
    def load_npz(cls, path: str | Path) -> SimulationResult:
        """Read a result written by :meth:`save_npz`.

        Raises:
            InvalidInputError: not such a file.
        """
        try:
            with np.load(Path(path), allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {name: data[_NPZ_KEYS.get(name, name)] for name in cls._ARRAYS}
                comps = {k[3:]: data[k] for k in data.files if k.startswith("ff_")}
        except (OSError, KeyError, ValueError) as exc:
            raise InvalidInputError("path", f"{path} is not a saved simulation ({exc})") from None
        return cls(**arrays, ff_components=comps, settings=meta["settings"], status=meta["status"])

    @staticmethod
    def read_csv(path: str | Path) -> dict[str, np.ndarray]:
        """Read a file written by :meth:`save_csv` back as ``{column: (n,) array}``.

        Raises:
            InvalidInputError: missing file or not such a CSV.
        """
        path = Path(path)
        try:
            with path.open(encoding="utf-8") as fh:
                header = fh.readline().strip().split(",")
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except (OSError, ValueError) as exc:
            raise InvalidInputError(
                "path", f"cannot read {path} as a simulation CSV ({exc})"
            ) from None
        if header[:1] != ["t"] or data.shape[1] != len(header):
            raise InvalidInputError(
                "path", f"{path} is not a simulation CSV (header {header[:3]}…)"
            )
        return {name: data[:, k] for k, name in enumerate(header)}

    def save_csv(self, path: str | Path) -> Path:
        """Write the main series as CSV (one row per sample), atomically: streamed to a
        temporary file beside ``path`` in blocks of :data:`CSV_ROWS` rows (the text of one
        block in memory at a time), which replaces ``path`` at the end (on a failure or
        Ctrl-C it is removed, an existing ``path`` left as it was)."""
        cols = ["t"]
        cols += [f"err_{a}" for a in AXES]
        cols += [f"base_{a}" for a in ("x", "y", "z")]
        n_a = self.actuator_q.shape[1]
        cols += [f"q{i}" for i in range(n_a)] + [f"q_d{i}" for i in range(n_a)]
        cols += [f"F{i}" for i in range(n_a)] + [f"F_ff{i}" for i in range(n_a)]
        out = open_atomic(path)
        with out as fh:
            fh.write((",".join(cols) + "\n").encode("utf-8"))  # np.savetxt's header line
            for lo in range(0, self.time.shape[0], CSV_ROWS):
                rows = slice(lo, lo + CSV_ROWS)
                data = np.column_stack(
                    [
                        self.time[rows],
                        self.tool_error[rows],
                        self.base_in_world[rows, :3, 3],
                        self.actuator_q[rows],
                        self.q_d[rows],
                        self.force[rows],
                        self.force_ff[rows],
                    ]
                )
                buf = io.StringIO()
                np.savetxt(buf, data, delimiter=",", fmt="%.10g")
                fh.write(buf.getvalue().encode("utf-8"))
        return out.target


CSV_ROWS = 4096
"""Rows :meth:`SimulationResult.save_csv` formats at a time."""


def _renamed(old: str, new: str) -> None:
    """The DeprecationWarning of a renamed attribute, at its reader's line."""
    warnings.warn(f"{old} is deprecated; use {new}", DeprecationWarning, stacklevel=3)


_NPZ_KEYS = {"actuator_q": "slider_q", "actuator_qd": "slider_qd"}
"""The saved file's keys of the fields renamed since the format was fixed (.npz files
written before and after read alike)."""


def _limit_array(value, missing: float) -> np.ndarray:
    """A recorded limit (one number, or one per actuator; ``None``: none) as floats."""
    if isinstance(value, list):
        return np.array([missing if v is None else v for v in value], dtype=float)
    return np.asarray(missing if value is None else value, dtype=float)


def _limit_value(value):
    """A recorded limit as reported: a float (or ``None``), or a list per actuator."""
    if isinstance(value, list):
        return [None if v is None else float(v) for v in value]
    return None if value is None else float(value)


def _recorded(values, missing: float):
    """Limits (n_a,) for the settings: one number when all agree, ``None`` for no limit."""
    out = [None if v == missing else float(v) for v in np.asarray(values, dtype=float)]
    return out[0] if all(v == out[0] for v in out) else out


LIMIT_ALIASES = {
    "max_force_N": "max_force",
    "force_limit_N": "force_limit",
    "max_speed_m_s": "max_speed",
    "speed_limit_m_s": "speed_limit",
    "stroke_margin_m": "position_margin",
}
"""The names :meth:`SimulationResult.limits` first gave its values (in the prismatic
actuators' units) -> their unit-neutral names; both are in the dict it returns."""


def limit_settings(limits: ActuatorLimits) -> dict:
    """The actuators' limits a run is checked against (JSON-serialisable)."""
    return {
        "force_N": _recorded(limits.force, np.inf),
        "speed_m_s": _recorded(limits.velocity, np.inf),
        "stroke_min_m": [None if v == -np.inf else float(v) for v in limits.position[:, 0]],
        "stroke_max_m": [None if v == np.inf else float(v) for v in limits.position[:, 1]],
    }


def actuator_units(chain: ClosedChain) -> dict:
    """Units of a chain's actuator force, speed and position: ``N, m/s, m`` (prismatic),
    ``N m, rad/s, rad`` (revolute), both where the chain mixes them."""
    kinds = set(actuator_kinds(chain))
    units = {"prismatic": ("N", "m/s", "m"), "revolute": ("N m", "rad/s", "rad")}
    if len(kinds) == 1:
        force, speed, position = units[kinds.pop()]
    else:
        force, speed, position = (" or ".join(u) for u in zip(*units.values(), strict=True))
    return {"force": force, "speed": speed, "position": position}


def format_limit(value: float | list[float | None] | None, unit: str) -> str:
    """A limit for a message: ``40 N``, ``none``, or ``[5, 5, 2] N``."""
    if isinstance(value, list):
        return "[" + ", ".join("none" if v is None else f"{v:g}" for v in value) + f"] {unit}"
    return "none" if value is None else f"{value:g} {unit}"
