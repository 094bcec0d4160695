r"""The controller of the paper's Fig. 3: a PD servo per actuator plus disturbance feed-forward.

It runs on any closed chain; what it needs of the robot comes in as a *control
model* (:class:`ControlModel`): the references of the actuators, their mass
matrix, and the feed-forward forces by name. The default for a
:class:`~itd_pin.model.chain.ClosedChain` is :class:`PinocchioControlModel`
(tool IK with the closures and Pinocchio's closed-loop inverse dynamics); a
robot with its own closed forms supplies its model through
``control_model()`` (the ITD II's ``Robot``: eqs. 1–19, see
:mod:`itd_pin.robots.itd2.models`).

**References.** ``q_d, q̇_d`` come from the inverse kinematics of the desired
tool motion in the world and the *measured* base motion.

**PD servo.** :math:`F_{PD} = M_q (\Omega^2 e + 2\Omega \dot e)`, with
:math:`e = q_d - q`, the actuator-space mass matrix :math:`M_q` at the
reference pose, critically damped at the servo frequency :math:`\Omega`
[rad/s] (the paper: 60 1/s; its Fig. 7 sweeps 10–60).

**Feed-forward.** :math:`F_{FF}` from the inverse dynamics of (desired tool
motion, measured base pose, twist and acceleration), by a
:class:`~itd_pin.control.feedforward.FeedForward` member: a name the
:mod:`~itd_pin.control.feedforward` registry maps to one for this robot
(:attr:`ControllerConfig.feedforward`; :func:`~itd_pin.control.feedforward.names`
lists them), or a member given as it is. Any chain offers ``none``, ``pinocchio``
and ``pinocchio_no_velocity_terms``; the ITD II adds its closed form with or without
the velocity terms, Pinocchio on the lumped or distributed chain and an identified
model (:mod:`itd_pin.robots.itd2.feedforward`).

**Gravity compensation** is its own switch: with it, the feed-forward
includes the model's gravity forces (for ``none``: only them); without it,
they are removed. Reports say which the PD-only baseline used.

**Timing paths.** Each use of the measured base has its own latency, in
seconds on top of the base sensor's (:class:`ControllerConfig`):
``reference_delay`` for the kinematic reference ``q_d, q̇_d`` (and ``M_q``),
``feedforward_delay`` for the feed-forward, ``gravity_path`` says whether the
gravity forces come with the feed-forward or from the reference path's pose,
and ``hold`` whether the feed-forward is sampled and held or evaluated half a
sample ahead to compensate the hold. A path delay is a FIFO of whole samples
in the controller (noise included), holding the first sample until it fills.
``computation_delay`` is the time the controller takes to compute a force: the
force applied over sample ``k`` was computed at ``k - n`` from that sample's
measurements (the actuators' encoders and the base, every path), for the desired
tool motion at ``k`` (known in advance); the loop reads the encoders ``n`` samples
late and the plan's base paths take ``n`` more samples of FIFO.
The defaults (0, 0, ``"feedforward"``, ``"zoh"``) are the controller of
``itd-pin reproduce --profile device``: every path sees the sensor's delay.

The base motion does not depend on the actuators, so the references and the
feed-forward for a whole run are computed in one batch (:meth:`Controller.plan`)
from the sensor signals, or chunk by chunk with the same bits
(:meth:`Controller.plan_rows`: the closed loop's); only the PD acts on the sampled
actuator measurements.
(Over 500 lines: the configuration, its timing paths and the plan they shape are one
controller's; the sensors and the feed-forward members live apart.)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from itd_pin._validation import finite_real, plain
from itd_pin.control.feedforward import FeedForward, as_chain, build, is_feedforward, tool_states
from itd_pin.exceptions import InvalidInputError
from itd_pin.model.chain import ClosedChain
from itd_pin.state import BodyState

GRAVITY_PATHS: tuple[str, ...] = ("feedforward", "reference")
"""Where the gravity compensation takes its base pose: the feed-forward's path
or the reference path (the pose the servo tracks, i.e. the current pose)."""

HOLDS: tuple[str, ...] = ("zoh", "compensated")
"""``"zoh"``: the sampled force is held over the sample; ``"compensated"``: the
feed-forward (and gravity, on either path) is evaluated half a sample ahead,
which cancels the hold's average lag of half a sample."""

_TOL = 1e-9


def _samples(value: float, sample_time: float) -> int | None:
    """``value / sample_time`` when it is a whole number (else ``None``)."""
    ratio = value / sample_time
    k = round(ratio)
    return k if abs(ratio - k) <= _TOL * max(1.0, abs(ratio)) else None


MAX_OMEGA_T = 1.0
r"""Stability limit of Ω·T for the sampled servo: the critically damped PD
:math:`M_q(\Omega^2 e + 2\Omega\dot e)` acting through a zero-order hold on the actuator mass
(a double integrator) has the closed-loop characteristic polynomial
:math:`z^2 - (2 - 2x - x^2/2) z + (1 - 2x + x^2/2)`, :math:`x = \Omega T`, whose root reaches
:math:`z = -1` at :math:`x = 1` (``tests/simulation/test_limits.py`` checks it against scipy's ZOH
discretisation). The plant's inertia is not exactly the model's, so a real loop diverges a little
earlier (Ω·T = 0.99 does, with the default robot)."""


@dataclass(frozen=True)
class ControllerConfig:
    """Controller settings.

    Attributes:
        omega: [rad/s] servo-loop frequency Ω (> 0).
        feedforward: a :class:`~itd_pin.control.feedforward.FeedForward` member, a
            name the registry offers for the controller's robot
            (:func:`itd_pin.control.feedforward.names`; checked when the
            :class:`Controller` is built), or ``None`` (the default): the robot's
            default, ``"closed_form"`` for the ITD II, ``"pinocchio"`` for a chain.
        gravity_compensation: include the model's gravity forces.
        sample_time: [s] controller sample time (zero-order hold on the forces).
        ff_lead: [s] prediction horizon of the feed-forward (>= 0). 0 is the paper's
            controller. The zero-order hold delays a sampled force by half a sample
            on average, which limits the feed-forward (the residual error scales
            with the sample time); ``sample_time / 2`` compensates it, and adding
            the sensor delay compensates the latency too. The measured base motion
            is extrapolated by a Taylor series (measured acceleration, jerk from
            the difference of successive samples); the desired tool motion is
            evaluated at the lead time.
        delay_compensation: [s] predict the measured base motion this far ahead
            (>= 0; typically the known sensor delay) for the references and the
            feed-forward, by the same Taylor series. 0 is the paper's controller.
        reference_delay: [s] extra latency (>= 0, a whole number of samples) of the
            base measurement that feeds the kinematic reference ``q_d, q̇_d`` and
            ``M_q``, on top of the base sensor's delay.
        feedforward_delay: [s] the same for the feed-forward path.
        gravity_path: one of :data:`GRAVITY_PATHS`: the gravity forces are computed
            from the feed-forward's base measurement (``"feedforward"``) or from
            the reference path's (``"reference"``).
        hold: one of :data:`HOLDS`: ``"compensated"`` adds half a sample to the
            feed-forward's lead (:attr:`feedforward_lead`) and evaluates gravity
            from the reference path half a sample ahead (both forces are held).
        computation_delay: [s] from the measurements to the force they give (>= 0, a
            whole number of samples; module doc): 0 is the paper's controller, one
            sample a controller that applies at the next tick what it computed at this.
        identified: deprecated: a robot's member's own option (the ITD II's
            ``feedforward="identified"`` reads it, and warns); pass the member instead,
            ``feedforward=Identified(robot, model)``
            (:class:`itd_pin.robots.itd2.feedforward.Identified`).
    """

    omega: float = 60.0
    feedforward: str | FeedForward | None = None
    gravity_compensation: bool = True
    sample_time: float = 1e-3
    ff_lead: float = 0.0
    delay_compensation: float = 0.0
    reference_delay: float = 0.0
    feedforward_delay: float = 0.0
    gravity_path: str = "feedforward"
    hold: str = "zoh"
    identified: object = None
    computation_delay: float = 0.0

    _SECONDS = (
        "ff_lead",
        "delay_compensation",
        "reference_delay",
        "feedforward_delay",
        "computation_delay",
    )

    def __post_init__(self) -> None:
        for name in ("omega", "sample_time", *self._SECONDS):
            value = getattr(self, name)
            if finite_real(value) is None:
                raise InvalidInputError(name, f"expected a finite number, got {value!r}")
            object.__setattr__(self, name, finite_real(value))  # 60 -> 60.0, 2**64 -> float
        if not (np.isfinite(self.omega) and self.omega > 0):
            raise InvalidInputError("omega", f"servo frequency must be > 0 rad/s, got {self.omega}")
        ff = self.feedforward
        if not (ff is None or (isinstance(ff, str) and ff) or is_feedforward(ff)):
            raise InvalidInputError(
                "feedforward",
                "expected a feed-forward name, a FeedForward (a str name, forces(tool, base) "
                f"and gravity(tool, base)) or None, got {ff!r}",
            )
        if not (np.isfinite(self.sample_time) and self.sample_time > 0):
            raise InvalidInputError("sample_time", f"must be > 0 s, got {self.sample_time}")
        if self.omega * self.sample_time >= MAX_OMEGA_T:
            raise InvalidInputError(
                "omega",
                f"Ω·T = {plain(self.omega * self.sample_time)} (Ω = {plain(self.omega)} rad/s, "
                f"T = {plain(self.sample_time)} s) makes the sampled PD servo unstable (it "
                f"needs Ω·T < {MAX_OMEGA_T:g}); use omega < "
                f"{plain(MAX_OMEGA_T / self.sample_time)} rad/s",
            )
        for name in self._SECONDS:
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidInputError(name, f"must be >= 0 s, got {value}")
        for name in ("reference_delay", "feedforward_delay", "computation_delay"):
            value = getattr(self, name)
            if _samples(value, self.sample_time) is None:
                raise InvalidInputError(
                    name,
                    f"must be a whole number of controller samples ({self.sample_time:g} s),"
                    f" got {value:g} s",
                )
        for name, allowed in (("gravity_path", GRAVITY_PATHS), ("hold", HOLDS)):
            if getattr(self, name) not in allowed:
                raise InvalidInputError(
                    name, f"expected one of {allowed}, got {getattr(self, name)!r}"
                )

    @property
    def reference_samples(self) -> int:
        """``reference_delay`` in controller samples."""
        return _samples(self.reference_delay, self.sample_time)

    @property
    def feedforward_samples(self) -> int:
        """``feedforward_delay`` in controller samples."""
        return _samples(self.feedforward_delay, self.sample_time)

    @property
    def computation_samples(self) -> int:
        """``computation_delay`` in controller samples."""
        return _samples(self.computation_delay, self.sample_time)

    @property
    def feedforward_lead(self) -> float:
        """[s] how far ahead the feed-forward is evaluated: ``ff_lead``, plus half a
        sample when ``hold == "compensated"``."""
        return self.ff_lead + (0.5 * self.sample_time if self.hold == "compensated" else 0.0)


@dataclass(frozen=True, eq=False)
class Plan:
    """References and feed-forward for every controller sample (leading axis = sample).

    Attributes:
        q_d: (n, n_a) [m or rad], qd_d: (n, n_a) [m/s or rad/s] references.
        mass_matrix: (n, n_a, n_a) [kg or kg m²] ``M_q`` at the reference pose.
        feedforward: (n, n_a) [N or N m] total feed-forward (gravity per the switch).
        components: ``{name: (n, n_a)}`` feed-forward parts (closed form models only).
    """

    q_d: np.ndarray
    qd_d: np.ndarray
    mass_matrix: np.ndarray
    feedforward: np.ndarray
    components: dict = field(default_factory=dict)


class ControlModel(Protocol):
    """What the controller needs of a robot besides its feed-forward (batched over
    samples, actuator order): the references of the actuators and their mass matrix."""

    def references(
        self, tool: BodyState, base: BodyState | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q_d (n, n_a), qd_d (n, n_a), M_q (n, n_a, n_a))`` for desired tool and
        measured base states (``base`` ``None`` for a fixed root)."""


class HasControlModel(Protocol):
    """A robot that provides its own :class:`ControlModel` (the ITD II's ``Robot``: its
    closed forms)."""

    def control_model(self) -> ControlModel:
        """The robot's control model."""


class HasClosedChain(Protocol):
    """A robot that provides its :class:`~itd_pin.model.chain.ClosedChain`
    (``closed_chain(config)``; the controller takes the default variant, ``config=None``)."""

    def closed_chain(self, config: object) -> ClosedChain:
        """The robot's chain for the plant variant ``config`` (``None``: the default)."""


ControlledRobot = ClosedChain | HasControlModel | HasClosedChain
"""What the controller takes as its robot: a :class:`~itd_pin.model.chain.ClosedChain`, a
robot with its own control model (:class:`HasControlModel`) or one with its chain
(:class:`HasClosedChain`)."""


class PinocchioControlModel:
    """The control model of any :class:`~itd_pin.model.chain.ClosedChain` on Pinocchio.

    References by tool IK with the closures
    (:func:`~itd_pin.control.feedforward.tool_states`: :meth:`ClosedChain.tool_state`,
    each sample started from the previous one), ``M_q`` the actuator-space mass matrix
    at the reference configuration (:meth:`ClosedChain.actuator_mass_matrix`). Its
    feed-forward members are the registry's (``"pinocchio"`` by default).

    Args:
        chain: the controller's model of the robot.
    """

    def __init__(self, chain: ClosedChain) -> None:
        if not isinstance(chain, ClosedChain):
            raise InvalidInputError("chain", f"expected a ClosedChain, got {type(chain).__name__}")
        self.chain = chain

    def references(
        self, tool: BodyState, base: BodyState | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """See :meth:`ControlModel.references`."""
        chain = self.chain
        qs, vs, _ = tool_states(chain, tool, base)
        q_d = np.array([chain.actuator_positions(q) for q in qs])
        mass = np.empty((len(qs), chain.n_actuated, chain.n_actuated))
        seen: dict[bytes, int] = {}  # a row repeating a configuration repeats its M_q
        first: list[int] = []  # the row where each distinct configuration first appears
        rows = []
        for k, q in enumerate(qs):
            j = seen.setdefault(q.tobytes(), len(seen))
            if j == len(first):
                first.append(k)
            rows.append(j)
        if first:  # the distinct configurations' M_q in one batch, in their first rows' order
            mass[:] = chain._actuator_mass_matrices(qs[first])[rows]
        return q_d, vs[:, chain.actuated_v], mass


def control_model(robot: ControlledRobot) -> ControlModel:
    """The control model of ``robot``: its own ``control_model()`` (the ITD II's closed
    forms), else :class:`PinocchioControlModel` of its :class:`ClosedChain` (the robot
    itself, or what its ``closed_chain(None)`` returns).

    Raises:
        InvalidInputError: none of these.
    """
    provider = getattr(robot, "control_model", None)
    if callable(provider):
        return provider()
    return PinocchioControlModel(as_chain(robot))


class Controller:
    """PD servo + disturbance feed-forward (see the module doc).

    Args:
        robot: the controller's model of the robot: a :class:`ClosedChain`, an object
            that provides its own :class:`ControlModel` through ``control_model()`` (the
            ITD II's ``Robot``), or one that provides its chain through
            ``closed_chain(config)`` (:func:`control_model`).
        config: :class:`ControllerConfig`; its ``feedforward`` a member, or a name the
            registry offers for ``robot`` (:func:`itd_pin.control.feedforward.build`).

    Attributes:
        robot: as given. model: its :class:`ControlModel`. feedforward: the
            :class:`~itd_pin.control.feedforward.FeedForward` member. config: the
            config, with ``feedforward`` resolved to the member's name.

    Raises:
        InvalidInputError: a feed-forward the robot does not offer.
    """

    def __init__(self, robot: ControlledRobot, config: ControllerConfig | None = None) -> None:
        self.robot = robot
        self.model = control_model(robot)
        config = config or ControllerConfig()
        self.feedforward: FeedForward = build(config.feedforward, robot, config)
        self.config = replace(config, feedforward=self.feedforward.name)

    def plan(
        self,
        tool: BodyState,
        base_measured: BodyState | None,
        tool_lead: BodyState | None = None,
    ) -> Plan:
        """References, mass matrices and feed-forward for batched desired tool and measured base.

        Args:
            tool: desired tool states at the sample times (batched).
            base_measured: measured base states at the sample times (batched); ``None``
                for a fixed root.
            tool_lead: desired tool states at the sample times plus ``ff_lead``
                (needed when ``ff_lead > 0``).

        Raises:
            UnreachablePoseError, SingularityError, AssemblyError: a reference leaves the
                workspace.
        """
        return self.plan_rows(tool, base_measured, tool_lead, 0)

    @property
    def plan_overlap(self) -> int:
        """The past samples the plan of a sample reads of the measured base and the desired
        tool (:meth:`plan_rows`): the longest base path's FIFO (the path delay and the
        computation delay) and one backward difference for each of the two Taylor
        extrapolations a path may chain (delay compensation, then the lead or the gravity's
        half sample)."""
        cfg = self.config
        n_c = cfg.computation_samples
        return max(cfg.reference_samples, cfg.feedforward_samples) + n_c + 2

    def plan_rows(
        self,
        tool: BodyState,
        base_measured: BodyState | None,
        tool_lead: BodyState | None,
        skip: int,
    ) -> Plan:
        """:meth:`plan` of the rows after the first ``skip``: the inputs' first ``skip`` rows
        are past samples that the delays and extrapolations read (at least
        :attr:`plan_overlap` of them, or all the run has before the first), so that the plan
        of a run's samples ``k0 ..`` is the rows ``k0 ..`` of the whole run's plan, bit for
        bit (the IK chains of a generic chain started from the previous sample's solution:
        :class:`~itd_pin.control.feedforward.pinocchio.warm_starts`)."""
        cfg = self.config
        base_ref, base_ff = self._base_paths(base_measured)
        cut = _Cut(skip)
        if skip:
            tool, base_ref = cut(tool), cut(base_ref)
        q_d, qd_d, mass = self.model.references(tool, base_ref)
        tool_ff = tool
        lead = cfg.feedforward_lead
        if lead > 0:
            if tool_lead is None:
                raise InvalidInputError(
                    "tool_lead", "a feed-forward lead > 0 needs the desired tool at t + lead"
                )
            base_ff = cut(_extrapolate(base_ff, lead, cfg.sample_time))
            tool_ff = cut(tool_lead)
        elif skip:
            base_ff = cut(base_ff)
        # gravity from the reference path: its pose, half a sample ahead when the hold is
        # compensated (the gravity force is held like the feed-forward)
        separate = cfg.gravity_compensation and cfg.gravity_path == "reference"
        separate = separate and (
            cfg.feedforward_samples != cfg.reference_samples or cfg.ff_lead > 0
        )
        g_tool, g_base = tool, base_ref
        if separate and cfg.hold == "compensated":
            half = 0.5 * cfg.sample_time
            g_tool = cut(extrapolate(cut.whole(tool), half, cfg.sample_time))
            g_base = cut(_extrapolate(cut.whole(base_ref), half, cfg.sample_time))
        ff, components = self._feedforward((tool_ff, base_ff), (g_tool, g_base), separate)
        return Plan(q_d=q_d, qd_d=qd_d, mass_matrix=mass, feedforward=ff, components=components)

    def _base_paths(self, base_measured: BodyState | None):
        """The measured base as the reference path and the feed-forward path see it."""
        cfg = self.config
        n_c = cfg.computation_samples  # the force applied at k was computed at k - n_c
        n_ref, n_ff = cfg.reference_samples + n_c, cfg.feedforward_samples + n_c
        if base_measured is None:
            return None, None
        base_ref = delayed(base_measured, n_ref)
        if cfg.delay_compensation > 0:
            base_ref = extrapolate(base_ref, cfg.delay_compensation, cfg.sample_time)
        if n_ff == n_ref:
            return base_ref, base_ref
        base_ff = delayed(base_measured, n_ff)
        if cfg.delay_compensation > 0:
            base_ff = extrapolate(base_ff, cfg.delay_compensation, cfg.sample_time)
        return base_ref, base_ff

    def _feedforward(self, ff_path, g_path, separate: bool):
        """``(forces (n, n_a), components)`` of the member with the gravity per the
        switch: from the feed-forward's path, or (``separate``) from ``g_path``'s poses."""
        cfg, member = self.config, self.feedforward
        (tool_ff, base_ff), (g_tool, g_base) = ff_path, g_path
        ff, components = member.forces(tool_ff, base_ff)
        ff = np.asarray(ff, dtype=float)
        named = bool(components)
        if not cfg.gravity_compensation or separate:
            if "gravity" in components:
                ff = ff - components.pop("gravity")
            else:
                ff = ff - member.gravity(tool_ff, base_ff)
        if separate:
            gravity = member.gravity(g_tool, g_base)
            ff = ff + gravity
            if named:
                components["gravity"] = gravity
        return ff, components

    def pd(self, plan: Plan, k: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
        """PD force at sample ``k`` for the measured actuator positions and velocities."""
        return self.pd_law(plan)(k, q, qd)

    @property
    def pd_gains(self) -> tuple[float, float]:
        """``(Ω², 2 Ω)`` [1/s², 1/s]: the PD's gains on the position and velocity errors
        (times ``M_q``: critically damped at Ω)."""
        omega = self.config.omega
        return omega * omega, 2.0 * omega

    def pd_law(self, plan: Plan) -> Callable[[int, np.ndarray, np.ndarray], np.ndarray]:
        """The PD of :meth:`pd` bound to ``plan``: ``law(k, q, qd) -> (n_a,)`` [N or N m].

        ``M_q(k) (Ω² (q_d - q) + 2 Ω (q̇_d - q̇))``, the gains and the plan's arrays
        looked up once (the closed loop calls it every sample).
        """
        kp, kd = self.pd_gains
        mass, q_d, qd_d = plan.mass_matrix, plan.q_d, plan.qd_d

        def law(k: int, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
            return mass[k] @ (kp * (q_d[k] - q) + kd * (qd_d[k] - qd))

        return law


class _Cut:
    """The rows after the first ``skip`` of a plan's batched inputs, each distinct input cut
    once (so that paths that share an input share its cut: the feed-forward's IK cache);
    :meth:`whole` the uncut input of a cut one."""

    def __init__(self, skip: int) -> None:
        self.skip = skip
        self._cuts: dict[int, tuple] = {}

    def __call__(self, states: BodyState | None) -> BodyState | None:
        if states is None or not self.skip:
            return states
        for _whole, cut in self._cuts.values():
            if cut is states:  # cut already
                return states
        kept = self._cuts.get(id(states))
        if kept is None:
            kept = self._cuts[id(states)] = (states, states[self.skip :])
        return kept[1]

    def whole(self, states: BodyState | None) -> BodyState | None:
        for whole, cut in self._cuts.values():
            if cut is states:
                return whole
        return states


def _extrapolate(states: BodyState | None, lead: float, sample_time: float):
    """:func:`extrapolate`, passing ``None`` (a fixed root) through."""
    return None if states is None else extrapolate(states, lead, sample_time)


def delayed(states: BodyState, samples: int) -> BodyState:
    """Sampled states ``samples`` samples later (a FIFO): sample ``k`` gets ``k - samples``,
    the first sample standing in until the buffer has filled."""
    if samples == 0:
        return states
    idx = np.maximum(np.arange(states.pose.shape[0]) - samples, 0)
    # rows of checked states: valid as they are (no second check)
    return BodyState._unchecked(states.pose[idx], states.twist[idx], states.acceleration[idx])


def extrapolate(states: BodyState, lead: float, sample_time: float) -> BodyState:
    """Predict sampled rigid-body states ``lead`` [s] ahead (third-order Taylor series).

    The jerk and the angular jerk are the backward differences of the sampled
    accelerations (zero at the first sample). The rotation advances by the
    rotation vector ``ω L + α L²/2 + ζ L³/6`` (world axes).
    """
    import pinocchio as pin

    acc = states.acceleration
    jerk = np.zeros_like(acc)
    jerk[1:] = (acc[1:] - acc[:-1]) / sample_time
    v, w = states.twist[:, :3], states.twist[:, 3:]
    a, al = acc[:, :3], acc[:, 3:]
    j, zeta = jerk[:, :3], jerk[:, 3:]
    lead2, lead3 = lead * lead / 2.0, lead**3 / 6.0
    pose = states.pose.copy()
    pose[:, :3, 3] += v * lead + a * lead2 + j * lead3
    rotvec = w * lead + al * lead2 + zeta * lead3
    for k in range(pose.shape[0]):
        pose[k, :3, :3] = pin.exp3(rotvec[k]) @ pose[k, :3, :3]
    twist = states.twist + acc * lead + jerk * lead2
    return BodyState(pose, twist, acc + jerk * lead)


__all__ = [
    "GRAVITY_PATHS",
    "HOLDS",
    "ControlModel",
    "ControlledRobot",
    "Controller",
    "ControllerConfig",
    "HasClosedChain",
    "HasControlModel",
    "PinocchioControlModel",
    "Plan",
    "control_model",
    "delayed",
    "extrapolate",
]
