"""The closed loop of the paper's Fig. 3 for any closed chain: sensors → controller → hold → plant.

:func:`simulate` runs it on a :class:`~itd_pin.model.chain.ClosedChain` or on a
robot that provides one (the ITD II's ``Robot``: ``closed_chain(config)`` for
the plant, ``control_model()`` for the controller's closed forms), and returns
a :class:`SimulationResult` with the time series and the paper's metrics
(transfer factors, RMS, max, circle-test error, actuator limits).

The loop, one short step each (docs/LOOPS.md):

1. :func:`_setup` — validate the arguments, build controller, sensors and plant;
2. :func:`_plan` — the desired tool motion, the measured base motion, and from
   them the references and feed-forward of every sample (the base does not
   depend on the actuators: one batch);
3. :func:`_loop` — every controller sample (:func:`_control`): the actuator encoders →
   PD + feed-forward (``Controller.pd_law``) → saturation at the actuator limits
   (:func:`~itd_pin.simulation.engine.clip_forces`) → the plant over one sample, forces
   held; the state recorded;
4. :func:`_result` — the time series (poses and actuators from the recorded
   states), settings and metrics.

Step 3 runs on the stepping engine (:mod:`itd_pin.simulation.engine`), the one driver
of :meth:`Plant.simulate <itd_pin.simulation.plant.Plant.simulate>` too: the states in
arrays allocated once per run and checked in blocks of :data:`CHECK_EVERY` samples at
the first failing state's time (bit for bit a check after every sample), and, with
ideal encoders on the compiled plant, each block in one compiled call
(``closed_loop_into``; equal to the sample-by-sample loop to rounding).
``tests/test_simulate_loop.py`` holds the three together.
"""

from __future__ import annotations

import io
import json
import sys
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from itd_pin._io import write_bytes_atomic, write_text_atomic
from itd_pin.compiled import log3_batch
from itd_pin.control.controller import Controller, ControllerConfig
from itd_pin.control.sensors import Sensors
from itd_pin.exceptions import (
    ActuatorLimitWarning,
    AssemblyError,
    InvalidInputError,
    ItdError,
    SingularityError,
    StrokeLimitError,
    UnreachablePoseError,
)
from itd_pin.model.chain import ClosedChain
from itd_pin.motion import AXES, CirclePath, MultiSine
from itd_pin.simulation.engine import NoBar, Stepper, clip_forces
from itd_pin.simulation.plant import IntegrationError, Plant, PlantConfig, actuator_kinds
from itd_pin.state import BodyState

_TOL = 1e-9


def _is_multiple(value: float, unit: float) -> bool:
    ratio = value / unit
    return abs(ratio - round(ratio)) <= _TOL * max(1.0, abs(ratio))


def _stimulus(base) -> dict | None:
    """Axis, amplitude and frequency of a single-sinusoid base motion (else ``None``)."""
    if not isinstance(base, MultiSine):
        return None
    active = np.argwhere(base.amplitudes != 0)
    if active.shape[0] != 1:
        return None
    j, k = active[0]
    return {
        "axis": AXES[k],
        "amplitude": float(base.amplitudes[j, k]),
        "frequency": float(base.frequencies[j, k]),
    }


def _pose_error(actual: np.ndarray, desired: np.ndarray) -> np.ndarray:
    """(n, 6) error of actual vs desired: position [m], rotation vector [rad], world axes."""
    out = np.empty((actual.shape[0], 6))
    out[:, :3] = actual[:, :3, 3] - desired[:, :3, 3]
    # the products in one batched call (the same per-matrix products), then pin.log3 of
    # each in one compiled call
    out[:, 3:] = log3_batch(actual[:, :3, :3] @ np.swapaxes(desired[:, :3, :3], 1, 2))
    return out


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

    @property
    def slider_q(self) -> np.ndarray:
        """``actuator_q`` (deprecated name)."""
        return self.actuator_q

    @property
    def slider_qd(self) -> np.ndarray:
        """``actuator_qd`` (deprecated name)."""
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
            ``max_force_N`` (peak ``|force|`` applied, every actuator), ``force_limit_N``,
            ``max_speed_m_s`` (peak ``|actuator speed|``), ``speed_limit_m_s``,
            ``stroke_margin_m`` (smallest distance of an actuator to an end of its stroke;
            negative: outside; ``None`` without stroke limits) and ``violated`` (the limits
            exceeded: a sorted list of ``"force"``, ``"speed"``, ``"stroke"``; empty when
            none). A limit is one number when every actuator has the same, else a list
            (``None``: no limit); revolute actuators in [N m], [rad/s], [rad]. Limits are
            the plant chain's (``settings["actuator_limits"]``: the ITD II's
            ``RobotParams``, a URDF's ``<limit effort velocity lower upper>``).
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
        return {
            "max_force_N": max_force,
            "force_limit_N": _limit_value(lim["force_N"]),
            "max_speed_m_s": max_speed,
            "speed_limit_m_s": _limit_value(lim["speed_m_s"]),
            "stroke_margin_m": margin if np.isfinite(margin) else None,
            "violated": sorted(violated),
        }

    def saturated_fraction(self) -> float:
        """Share of the samples in which some commanded force (PD + FF) was clipped."""
        if not self.settings.get("saturate"):
            return 0.0
        clipped = np.abs(self.force_pd + self.force_ff - self.force) > 1e-12
        return float(np.mean(np.any(clipped, axis=1)))

    def metrics(self, settle: float | None = None) -> dict:
        """The JSON metrics of ``itd-pin simulate --json``."""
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

    def save_npz(self, path) -> Path:
        """Write every series and the settings to ``path`` (.npz), atomically."""
        path = Path(path)
        buf = io.BytesIO()
        arrays = {_NPZ_KEYS.get(name, name): getattr(self, name) for name in self._ARRAYS}
        arrays.update({f"ff_{k}": v for k, v in self.ff_components.items()})
        meta = {"settings": self.settings, "status": self.status}
        np.savez_compressed(buf, meta=np.array(json.dumps(meta)), **arrays)
        return write_bytes_atomic(path, buf.getvalue())

    @classmethod
    def load_npz(cls, path) -> SimulationResult:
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
    def read_csv(path) -> dict[str, np.ndarray]:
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

    def save_csv(self, path) -> Path:
        """Write the main series as CSV (one row per sample), atomically."""
        cols = ["t"]
        cols += [f"err_{a}" for a in AXES]
        cols += [f"base_{a}" for a in ("x", "y", "z")]
        n_a = self.actuator_q.shape[1]
        cols += [f"q{i}" for i in range(n_a)] + [f"q_d{i}" for i in range(n_a)]
        cols += [f"F{i}" for i in range(n_a)] + [f"F_ff{i}" for i in range(n_a)]
        data = np.column_stack(
            [
                self.time,
                self.tool_error,
                self.base_in_world[:, :3, 3],
                self.actuator_q,
                self.q_d,
                self.force,
                self.force_ff,
            ]
        )
        buf = io.StringIO()
        np.savetxt(buf, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
        return write_text_atomic(path, buf.getvalue())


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


def _limit_settings(limits) -> dict:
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


def format_limit(value, unit: str) -> str:
    """A limit for a message: ``40 N``, ``none``, or ``[5, 5, 2] N``."""
    if isinstance(value, list):
        return "[" + ", ".join("none" if v is None else f"{v:g}" for v in value) + f"] {unit}"
    return "none" if value is None else f"{value:g} {unit}"


def _check_simulate_arguments(robot, tool, controller, sensors, plant, duration, seed):
    """Types of :func:`simulate`'s arguments, each refused by name (before any work)."""
    if not isinstance(robot, ClosedChain) and not callable(getattr(robot, "closed_chain", None)):
        raise InvalidInputError(
            "robot",
            "expected a ClosedChain or a robot that provides one through closed_chain(config) "
            f"(the ITD II's Robot), got {type(robot).__name__}",
        )
    if not callable(getattr(tool, "state", None)):
        raise InvalidInputError(
            "tool",
            "expected a motion with state(t) -> BodyState (itd_pin.motion), "
            f"got {type(tool).__name__}",
        )
    for name, value, kinds in (
        ("controller", controller, (Controller, ControllerConfig)),
        ("sensors", sensors, (Sensors,)),
        ("plant", plant, (Plant, PlantConfig)),
    ):
        if value is not None and not isinstance(value, kinds):
            want = " or ".join(k.__name__ for k in kinds)
            raise InvalidInputError(
                name, f"expected a {want} (or None), got {type(value).__name__}"
            )
    if isinstance(duration, bool) or not isinstance(
        duration, (int, float, np.integer, np.floating)
    ):
        raise InvalidInputError("duration", f"expected a number of seconds, got {duration!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InvalidInputError("seed", f"expected an integer >= 0, got {seed!r}")


def _check_base(base, hand_held: bool) -> None:
    """A hand-held root needs the hand's motion; a fixed root takes none."""
    if hand_held and not callable(getattr(base, "state", None)):
        raise InvalidInputError(
            "base",
            "expected a motion with state(t) -> BodyState (itd_pin.motion), "
            f"got {type(base).__name__}",
        )
    if not hand_held and base is not None:
        raise InvalidInputError(
            "base", "the robot's root is fixed in the world: the hand cannot move it (pass None)"
        )


def _check_base_timing(base, duration: float, ts: float, delay: float) -> None:
    """The base motion against the controller: Nyquist, the run's length, a recording's end."""
    fmax = float(getattr(base, "max_frequency", 0.0) or 0.0)
    nyquist = 0.5 / ts
    if fmax >= nyquist:
        raise InvalidInputError(
            "base",
            f"its {fmax:g} Hz lies at or beyond the controller's Nyquist frequency "
            f"{nyquist:g} Hz (sample time {ts:g} s): the sampled controller cannot follow it; "
            f"use a base motion below {nyquist:g} Hz",
        )
    if delay >= duration:
        raise InvalidInputError(
            "delay",
            f"the sensor delay {delay:g} s is not shorter than the run ({duration:g} s): "
            "the controller would see no base motion; lengthen the run or shorten the delay",
        )
    times = getattr(base, "times", None)
    if times is not None and len(times) and float(times[-1]) < duration - 1e-12:
        raise InvalidInputError(
            "duration",
            f"the recorded base motion ends at {float(times[-1]):g} s, before the run's "
            f"{duration:g} s; run at most {float(times[-1]):g} s",
        )


def _outside_workspace(exc: ItdError, times: np.ndarray, hand_held: bool) -> InvalidInputError:
    """The references left the workspace: say so about the motions, not about a tool pose."""
    sample = getattr(exc, "sample", None)
    when = f" at t = {times[sample]:.4g} s" if sample is not None and sample < len(times) else ""
    if isinstance(exc, UnreachablePoseError):
        why = f"strut {exc.strut} would be {exc.excess * 1e3:.3g} mm too short"
    elif isinstance(exc, StrokeLimitError):
        lo, hi = exc.stroke
        who = f"slider {exc.slider}" if exc.actuator is None else f"actuator {exc.actuator}"
        scale, unit = (1e3, "mm") if exc.unit == "m" else (1.0, exc.unit)
        why = (
            f"{who} would need q = {exc.position * scale:.4g} {unit}, its stroke is "
            f"[{lo * scale:.4g}, {hi * scale:.4g}] {unit}"
        )
    elif isinstance(exc, AssemblyError):
        why = f"inverse kinematics stopped at a residual of {exc.residual:.3g}"
    else:
        why = "a strut would lie across its guide (singularity)"
    if not hand_held:
        return InvalidInputError(
            "tool",
            f"the tool path leaves the robot's workspace{when} ({why}); reduce its extent",
        )
    return InvalidInputError(
        "base",
        f"the base motion takes the tool out of the robot's workspace{when} ({why}); "
        "reduce the base motion's amplitude (or the tool path's extent)",
    )


def _diverged(exc: ItdError, config: ControllerConfig) -> ItdError:
    """The plant blew up in closed loop: name the likely cause. Near the sampled servo's
    stability limit (Ω·T -> 1) that is the gain, not the plant step."""
    from itd_pin.control.controller import MAX_OMEGA_T

    x = config.omega * config.sample_time
    if x < 0.5 * MAX_OMEGA_T:
        return exc
    return InvalidInputError(
        "omega",
        f"the closed loop diverged at t = {getattr(exc, 'time', 0.0):.4g} s; Ω·T = {x:.3g} is "
        f"near the sampled servo's stability limit {MAX_OMEGA_T:g} (the plant's inertia is not "
        "the model's): lower omega",
    )


@dataclass(eq=False)
class _Run:
    """One simulation's validated parts (what :func:`_setup` builds)."""

    robot: object
    base: object
    tool: object
    ctrl: Controller
    sens: Sensors
    plant: Plant
    n: int  # controller samples run (n + 1 recorded)
    substeps: int  # plant steps per controller sample
    times: np.ndarray  # (n + 1,) [s] sample times
    rngs: list
    settle: float | None
    saturate: bool
    base_delay: float
    seed: int
    grid: tuple | None = None  # the hand's motion on the plant's half-step grid


@dataclass(eq=False)
class _Record:
    """The per-sample series of a run: the plant's state at every sample (``q``, ``v``:
    (n + 1, nq), (n + 1, nv)), the closure residual after each sample's last step
    (``res``), the forces held from each sample on (``f``, ``fpd``)."""

    q: np.ndarray
    v: np.ndarray
    res: np.ndarray
    f: np.ndarray
    fpd: np.ndarray


_BLOCK_CHECKS = True  # False: the states checked as each sample ends (the reference; tests)
_NATIVE_LOOP = True  # False: the compiled loop sample by sample from Python (tests)

CHECK_EVERY = 500
"""Controller samples between two checks of the plant's states on the compiled plant
(the robot's ``check_states`` and the stroke, vectorised over the block; the Python
plant's are checked every sample); a failure is reported at its own time, as a check
after every step would. Each check (and each compiled call of the native loop) costs
about 0.1 ms after a block of steps, so fewer, larger blocks are cheaper; a failure
costs at most one block of steps past it."""


def simulate(
    robot,
    base,
    tool,
    controller: Controller | ControllerConfig | None = None,
    sensors: Sensors | None = None,
    plant: Plant | PlantConfig | None = None,
    duration: float = 1.0,
    seed: int = 0,
    settle: float | None = None,
    progress: bool | None = None,
    saturate: bool = False,
) -> SimulationResult:
    """Run the closed loop: sampled PD + feed-forward on the plant, base moved by the hand.

    Args:
        robot: the controller's model: a :class:`~itd_pin.model.chain.ClosedChain`
            (Pinocchio feed-forward), or a robot that provides its chain and its control
            model (``closed_chain(config)``, ``control_model()``: the ITD II's ``Robot``
            with its closed forms). The plant may differ: ``plant``.
        base: the hand's motion of the base (``state(t) -> BodyState``, world); ``None``
            for a chain whose root is fixed in the world.
        tool: the desired tool motion in the world (same protocol).
        controller: a :class:`Controller` or its config (default: Ω = 60 1/s, the robot's
            default feed-forward: the ITD II's closed form, a chain's Pinocchio model).
        sensors: :class:`Sensors` (default: one sample of delay, no noise).
        plant: a :class:`Plant` or its config (default: the robot's own chain; the ITD II:
            distributed struts, no friction).
        duration: [s] simulated time (at least one controller sample).
        seed: seed of every random draw (sensor noise); same seed, same run.
        settle: [s] start of the steady state for the metrics (default: a third of the run).
        progress: show a progress bar (default: only on a terminal).
        saturate: model real actuators: every force is clipped at the plant chain's
            force limit (``ActuatorLimits.force``: the ITD II's
            ``RobotParams.actuator_force_limit``, a URDF's ``effort``; the tracking error
            shows the consequence). Either way the run tracks force, speed and stroke
            against the plant's limits (:meth:`SimulationResult.limits`) and warns
            (:class:`ActuatorLimitWarning`) when one is exceeded.

    Raises:
        InvalidInputError: bad settings (the message says which and why).
        ItdError: the plant failed (stroke, divergence, invalid trajectory).
    """
    run = _setup(robot, base, tool, controller, sensors, plant, duration, seed, settle, saturate)
    tool_states, plan = _plan(run)
    pl = run.plant
    q, v = pl.initial_state(tool_states[0], base.state(0.0) if pl.hand_held else None)
    with _progress_bar(run.n, progress) as bar:
        rec = _loop(run, plan, q, v, bar)
    result = _result(run, tool_states, plan, rec)
    _warn_limits(result)
    return result


def _loop(run: _Run, plan, q, v, bar) -> _Record:
    """Step 3: every sample sense → control → clip → the plant's steps (the force held),
    on the stepping engine (:class:`~itd_pin.simulation.engine.Stepper`: the states in
    arrays allocated once, checked in blocks of :data:`CHECK_EVERY` samples on the
    compiled plant, a failure raised at the first failing state's time).

    With ideal encoders on the compiled plant each block runs in one compiled call
    (``closed_loop_into``: the PD's sums in column order, numpy's BLAS in its own, so
    equal to the sample-by-sample loop to rounding); otherwise sample by sample from
    Python (:func:`_control`; the block size changes nothing, bit for bit).
    """
    pl, n = run.plant, run.n
    block = CHECK_EVERY if pl.compiled is not None and _BLOCK_CHECKS else 1
    engine = Stepper(
        pl, n, run.substeps, run.ctrl.config.sample_time, block, _stroke_hint,
        base_motion=run.base, grid=run.grid, bar=bar,
    )  # fmt: skip
    fpd = np.empty((n + 1, pl.n_actuated))
    native = (
        run.grid is not None
        and run.sens.actuators.ideal
        and pl.chain.actuated_q is not None
        and _NATIVE_LOOP
    )
    if native:
        failure = engine.drive_native(_native_block(run, plan, engine, fpd), q, v)
    else:
        control = _control(run, plan, fpd)
        failure = engine.drive(control, q, v)
    if failure is not None:
        if isinstance(failure.error, IntegrationError):
            raise _diverged(failure.error, run.ctrl.config) from failure.error
        raise failure.error
    qs, vs, res = engine.states(q, v, 0.0)
    if not native:  # the force at the last sample, for the record
        engine.F[n] = control(n, qs[-1], vs[-1])
    return _Record(qs, vs, res, engine.F, fpd)


def _control(run: _Run, plan, fpd: np.ndarray):
    """The controller of sample ``k``: ``control(k, q, v) -> force`` from the plant's state:
    the actuators' encoders, PD + feed-forward (``Controller.pd_law``), the clip at the
    actuators' limit with ``saturate`` (the PD part recorded in ``fpd``)."""
    pl, encoders, rng = run.plant, run.sens.actuators, run.rngs[1]
    ideal = encoders.ideal
    law, ff = run.ctrl.pd_law(plan), plan.feedforward
    limit = pl.chain.limits.force if run.saturate else None

    def control(k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        qa, va = pl.actuators(q, v)
        if not ideal:
            qa, va = encoders.measure(qa, va, rng)
        f_pd = law(k, qa, va)
        fpd[k] = f_pd
        force = f_pd + ff[k]
        return force if limit is None else clip_forces(force, limit)

    return control


def _native_block(run: _Run, plan, engine: Stepper, fpd: np.ndarray):
    """:func:`_control` and the steps of samples ``k0 .. k1 - 1`` in one compiled call:
    ``block(q, v, k0, k1) -> (status, sample, steps done, value)`` (ideal encoders)."""
    pl, n, s = run.plant, run.n, run.substeps
    na = pl.n_actuated

    def rows(x):
        return np.ascontiguousarray(x, dtype=float)

    mass = rows(plan.mass_matrix).reshape(-1, na)
    q_d, qd_d, ff = rows(plan.q_d), rows(plan.qd_d), rows(plan.feedforward)
    kp, kd = run.ctrl.pd_gains
    clip = np.full(na, np.inf)
    if run.saturate:
        clip[:] = pl.chain.limits.force
    chain = pl.chain
    act_q, act_v = (
        np.ascontiguousarray(i, dtype=np.int64) for i in (chain.actuated_q, chain.actuated_v)
    )
    flat = (engine.Q.reshape(n * s, -1), engine.V.reshape(n * s, -1), engine.R.reshape(n * s))
    call = pl.compiled.closed_loop_into

    def block(q, v, k0: int, k1: int):
        return call(
            q, v, k0, k1, n, s, mass, q_d, qd_d, ff, kp, kd, clip, act_q, act_v,
            *run.grid, *flat, engine.F, fpd,
        )  # fmt: skip

    return block


def _stroke_hint(t: float) -> str:
    """The closed loop's hint on a stroke end at ``t`` [s]."""
    return f"at t = {t:.4f} s in closed loop"


def _setup(robot, base, tool, controller, sensors, plant, duration, seed, settle, saturate):
    """Validate the arguments and build the controller, the sensors and the plant."""
    _check_simulate_arguments(robot, tool, controller, sensors, plant, duration, seed)
    pl = plant if isinstance(plant, Plant) else Plant(robot, plant)
    _check_base(base, pl.hand_held)
    ctrl = controller if isinstance(controller, Controller) else Controller(robot, controller)
    sens = sensors or Sensors()
    ts, h = ctrl.config.sample_time, pl.config.step
    if not _is_multiple(ts, h):
        raise InvalidInputError(
            "sample_time",
            f"controller sample {ts:g} s must be a multiple of the plant step {h:g} s",
        )
    base_delay = sens.base.delay  # [s] the pure delay (0 where the sensing models its own)
    if not _is_multiple(base_delay, h):
        raise InvalidInputError(
            "delay",
            f"sensor delay {base_delay:g} s must be a multiple of the plant step {h:g} s",
        )
    if not (np.isfinite(duration) and duration >= ts):
        raise InvalidInputError(
            "duration", f"must be at least one controller sample ({ts:g} s), got {duration}"
        )
    if settle is not None and not (
        isinstance(settle, (int, float)) and np.isfinite(settle) and 0 <= settle < duration
    ):
        raise InvalidInputError(
            "settle", f"must lie in [0, duration = {duration:g}) s, got {settle!r}"
        )
    if pl.hand_held:
        _check_base_timing(base, float(duration), ts, base_delay)
    pl.check_motion(base)
    n = int(np.floor(duration / ts + _TOL))
    rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)]
    run = _Run(
        robot, base, tool, ctrl, sens, pl, n, round(ts / h), np.arange(n + 1) * ts, rngs,
        settle, bool(saturate), base_delay, seed,
    )  # fmt: skip
    if pl.backend == "compiled":  # the hand's motion on the half-step grid, once for the run
        try:
            run.grid = pl.base_grid(base, 0.5 * h * np.arange(2 * n * run.substeps + 1))
        except ItdError:
            run.grid = None  # an invalid sample is reported by the step that reaches it
    return run


def _plan(run: _Run):
    """The desired tool states, the measured base, and the controller's plan from them."""
    times, ctrl = run.times, run.ctrl

    def batch(motion, name, offset=0.0):
        if callable(getattr(motion, "states", None)):  # one vectorised evaluation
            states = motion.states(times + offset if offset else times)
            if not isinstance(states, BodyState):
                raise InvalidInputError(name, "states(times) must return a BodyState")
            return states
        states = [motion.state(float(t) + offset) for t in times]
        for s in states[:1]:
            if not isinstance(s, BodyState):
                raise InvalidInputError(name, "state(t) must return a BodyState")
        return BodyState.stack(states)

    tool_states = batch(run.tool, "tool")
    base_measured = (
        run.sens.base.measure(run.base, times, run.rngs[0]) if run.plant.hand_held else None
    )
    lead = ctrl.config.feedforward_lead
    tool_lead = batch(run.tool, "tool", lead) if lead > 0 else None
    try:
        plan = ctrl.plan(tool_states, base_measured, tool_lead)
    except (UnreachablePoseError, StrokeLimitError, SingularityError, AssemblyError) as exc:
        raise _outside_workspace(exc, times, run.plant.hand_held) from exc
    return tool_states, plan


class _progress_bar:
    """A tqdm bar over the samples when ``show`` (default: on a terminal), else nothing."""

    def __init__(self, n: int, show: bool | None) -> None:
        self.n = n
        self.show = sys.stderr.isatty() if show is None else show
        self.bar = None

    def __enter__(self):
        if not self.show:
            return NoBar()
        from tqdm import tqdm

        self.bar = tqdm(total=self.n, desc="simulate", unit="sample", leave=False)
        return self.bar

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.close()


def _result(run: _Run, tool_states: BodyState, plan, rec: _Record) -> SimulationResult:
    """The recorded series (poses and actuators from the recorded states, in one pass),
    the settings and the metrics' inputs."""
    pl = run.plant
    m = rec.q.shape[0]
    tool_in_world, base_in_world = pl.pose_series(rec.q)
    actuator_q, actuator_qd = pl.actuator_series(rec.q, rec.v)
    desired = tool_states.pose[:m]
    return SimulationResult(
        time=run.times[:m],
        tool_in_world=tool_in_world,
        tool_desired=desired,
        base_in_world=base_in_world,
        tool_error=_pose_error(tool_in_world, desired),
        actuator_q=actuator_q,
        actuator_qd=actuator_qd,
        q_d=plan.q_d[:m],
        force=rec.f,
        force_pd=rec.fpd,
        force_ff=plan.feedforward[:m],
        ff_components={k: v[:m] for k, v in plan.components.items()},
        closure_residual=rec.res,
        settings=_settings(run),
        status="ok",
        q=rec.q,
    )


def _settings(run: _Run) -> dict:
    """What was simulated (JSON-serialisable)."""
    ctrl, pl, sens, n = run.ctrl.config, run.plant, run.sens, run.n
    ts = ctrl.sample_time
    chain = pl.chain
    settings = {
        "duration_s": float(n * ts),
        "sample_time_s": ts,
        "plant_step_s": pl.config.step,
        "plant_method": pl.config.method,
        "omega_rad_s": ctrl.omega,
        "feedforward": ctrl.feedforward,
        "ff_lead_s": ctrl.ff_lead,
        "delay_compensation_s": ctrl.delay_compensation,
        "reference_delay_s": ctrl.reference_delay,
        "feedforward_delay_s": ctrl.feedforward_delay,
        "gravity_path": ctrl.gravity_path,
        "hold": ctrl.hold,
        "gravity_compensation": ctrl.gravity_compensation,
        "delay_s": run.base_delay,
        **sens.base.noise(),
        "base_sensing": sens.base.settings() if pl.hand_held else None,
        "plant_strut_model": pl.config.strut_model,
        "plant_friction": pl.config.friction is not None,
        "plant_params_differ": _plant_differs(run.robot, pl),
        "seed": run.seed,
        "stimulus": _stimulus(run.base),
        "settle_s": float(n * ts / 3.0) if run.settle is None else float(run.settle),
        "saturate": run.saturate,
        "actuator_limits": _limit_settings(chain.limits),
    }
    if chain.owner is None:  # a chain from a file: say which, and what the metrics cover
        settings["robot"] = chain.source
        settings["task_axes"] = [AXES[i] for i in chain.task_axes]
        settings["actuator_units"] = actuator_units(chain)
    if isinstance(run.tool, CirclePath):
        settings["circle"] = {
            "start": run.tool.start.tolist(),
            "radius": run.tool.radius,
            "speed": run.tool.speed,
            "ramp": run.tool.ramp,
        }
    return settings


def _plant_differs(robot, pl: Plant) -> bool:
    """Whether the plant's mechanism is not the controller's model."""
    if isinstance(robot, ClosedChain):
        return pl.chain is not robot
    params = pl.config.params
    return params is not None and params != getattr(robot, "params", params)


def _warn_limits(result: SimulationResult) -> None:
    lim = result.limits()
    saturated = result.saturated_fraction()
    if not lim["violated"] and not saturated:
        return
    units = result.settings.get("actuator_units")  # a chain's; the ITD II's sliders: N, m/s
    f_unit, v_unit = (units["force"], units["speed"]) if units else ("N", "m/s")
    what = "actuator" if units else "slider"
    force_limit = format_limit(lim["force_limit_N"], f_unit)
    parts = []
    if "force" in lim["violated"]:
        parts.append(f"peak force {lim['max_force_N']:.3g} {f_unit} > limit {force_limit}")
    if "speed" in lim["violated"]:
        parts.append(
            f"peak {what} speed {lim['max_speed_m_s']:.3g} {v_unit} > limit "
            f"{format_limit(lim['speed_limit_m_s'], v_unit)}"
        )
    if saturated:
        parts.append(f"force saturated at ±{force_limit} in {saturated:.1%} of the samples")
    hint = (
        "the tracking error includes the saturation"
        if saturated
        else "real actuators could not do this (saturate=True models them)"
    )
    warnings.warn(f"actuator limits: {'; '.join(parts)}; {hint}", ActuatorLimitWarning, 3)


__all__ = ["ItdError", "SimulationResult", "actuator_units", "format_limit", "simulate"]
