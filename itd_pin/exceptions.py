"""Exceptions raised by itd-pin.

Every error the package raises on purpose derives from :class:`ItdError`, so
``except itd_pin.ItdError`` catches them all. The subclasses also derive from
the matching built-in (``ValueError``) so that generic handlers keep working.
Each carries the offending data as attributes and says in its message what was
wrong, the value, and the valid range or the fix.
"""

from __future__ import annotations


class ItdError(Exception):
    """Base class of every exception raised by itd-pin."""


class InvalidParameterError(ItdError, ValueError):
    """A :class:`~itd_pin.robots.itd2.RobotParams` field is invalid.

    Attributes:
        field: Name of the offending field.
    """

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"invalid robot parameter {field!r}: {message}")


class InvalidInputError(ItdError, ValueError):
    """A function argument has the wrong shape, type or a non-finite value.

    Attributes:
        argument: Name of the offending argument.
    """

    def __init__(self, argument: str, message: str) -> None:
        self.argument = argument
        self.message = message
        if argument.startswith("-"):  # a command-line flag: the CLI's words
            super().__init__(f"{argument}: {message}")
        else:
            super().__init__(f"invalid argument {argument!r}: {message}")


class UnreachablePoseError(ItdError, ValueError):
    """A tool pose cannot be assembled: a strut is too short to reach.

    Attributes:
        strut: Index (0-based) of the first strut that cannot reach.
        excess: How far [m] the horizontal slider–tool-joint distance exceeds
            the strut length (positive).
        sample: Index in the batch of the first failing sample, or ``None``
            for an unbatched call.
    """

    def __init__(self, strut: int, excess: float, sample: int | None = None) -> None:
        self.strut = strut
        self.excess = excess
        self.sample = sample
        where = "" if sample is None else f" (batch sample {sample})"
        super().__init__(
            f"pose unreachable{where}: strut {strut} (0-based) is {excess:.6g} m too short "
            "to reach its tool joint from its slider guide; move the tool back towards "
            "its home pose (see RobotParams.workspace_* for the designed range)"
        )


class SingularityError(ItdError, ValueError):
    """The mechanism is at (or numerically too near) a singular configuration.

    Attributes:
        strut: Index (0-based) of the strut concerned, or ``None``.
        value: The quantity that came too close to zero (e.g. ``r_st,z`` [m]).
        threshold: The threshold it was compared with.
    """

    def __init__(
        self, message: str, strut: int | None = None, value: float = 0.0, threshold: float = 0.0
    ) -> None:
        self.strut = strut
        self.value = value
        self.threshold = threshold
        super().__init__(message)


class ConvergenceError(ItdError, RuntimeError):
    """An iterative solve (e.g. projection onto the loop closures) did not converge.

    Attributes:
        residual: The residual norm reached [m].
        iterations: Number of iterations performed.
    """

    def __init__(self, message: str, residual: float, iterations: int) -> None:
        self.residual = residual
        self.iterations = iterations
        super().__init__(f"{message} (residual {residual:.3e} after {iterations} iterations)")


class UrdfLoopError(ItdError, ValueError):
    """A ``<loop>`` element of a URDF is malformed or names an unknown link."""


class StrokeLimitError(ItdError, ValueError):
    """An actuator (the ITD II: a slider) would have to move past the end of its stroke.

    Attributes:
        slider: Index (0-based) of the first offending actuator, in actuator order.
        position: The actuator position it would need [m] (revolute: [rad]).
        stroke: ``(stroke_min, stroke_max)`` of that actuator [m] ([rad]).
        sample: Index in the batch, or ``None`` for an unbatched call.
        actuator: Its joint's name (the message names it), or ``None``: the ITD II's
            closed forms, which say ``slider <index>``.
        unit: ``"m"`` or ``"rad"``, the position's.
    """

    def __init__(
        self,
        slider: int,
        position: float,
        stroke: tuple[float, float],
        sample: int | None = None,
        hint: str = "bring the tool back towards home or pass check_limits=False to compute anyway",
        actuator: str | None = None,
        unit: str = "m",
    ) -> None:
        self.slider = slider
        self.position = position
        self.stroke = stroke
        self.sample = sample
        self.actuator = actuator
        self.unit = unit
        where = "" if sample is None else f" (batch sample {sample})"
        who = f"slider {slider}" if actuator is None else f"actuator {actuator}"
        super().__init__(
            f"outside the workspace{where}: {who} at q = {position:.6g} {unit}, "
            f"its stroke is [{stroke[0]:.6g}, {stroke[1]:.6g}] {unit}; {hint}"
        )


class OutputPathError(ItdError, ValueError):
    """An output path cannot be written (checked before the work starts).

    Attributes:
        flag: The option or argument that named the path (``"--json"``).
        path: The path as given.
    """

    def __init__(self, flag: str, path: str, reason: str) -> None:
        self.flag = flag
        self.path = path
        super().__init__(f"{flag} {path}: {reason}")


class OutputWriteError(ItdError, OSError):
    """The operating system refused to write an output (read-only folder, disk full, ...).

    Attributes:
        flag: The option that named the path, or ``None`` when unknown.
        path: The path being written.
        os_error: The underlying :class:`OSError`.
    """

    def __init__(self, flag: str | None, path: str, os_error: OSError) -> None:
        self.flag = flag
        self.path = path
        self.os_error = os_error
        why = os_error.strerror or str(os_error)
        super().__init__(f"{flag + ' ' if flag else ''}{path}: cannot write ({why})")

    def __str__(self) -> str:  # OSError's __str__ would print the errno tuple
        return self.args[0]


class AssemblyError(ConvergenceError):
    """The loops of a closed chain cannot be closed for the given actuator positions.

    Out of reach or at a singular configuration: the Gauss–Newton projection stalled.
    The chain is never returned open.

    Attributes:
        residual: The largest closure gap reached [m] (or [rad] for a fixed loop).
        iterations: Number of iterations performed.
        q_actuated: The actuator positions asked for [m] or [rad].
    """

    def __init__(self, message: str, residual: float, iterations: int, q_actuated=None) -> None:
        self.q_actuated = q_actuated
        super().__init__(message, residual, iterations)


class ActuationError(InvalidInputError):
    """The actuated joints given do not match the chain's mobility (under/over-actuated).

    Attributes:
        mobility: Degrees of freedom of the closed chain (root held), from the rank of the
            closure Jacobian at the assembled configuration.
        n_actuated: Number of actuated joints given.
    """

    def __init__(self, message: str, mobility: int, n_actuated: int) -> None:
        self.mobility = mobility
        self.n_actuated = n_actuated
        super().__init__("actuated", message)


class ItdWarning(UserWarning):
    """Base class of every warning issued by itd-pin."""


class ActuatorLimitWarning(ItdWarning):
    """A run asked more of the actuators than their limits (force, speed, stroke)."""


class RecordingError(ItdError, ValueError):
    """A recording given for identification is unusable (missing column, wrong units, NaN,
    time stamps not increasing, too short).

    Attributes:
        column: The offending column or argument (e.g. ``"t"``, ``"q3"``, ``"motor_constant"``).
        cause: A short machine-readable cause (``"missing_column"``, ``"units"``, ``"nan"``,
            ``"time_not_increasing"``, ``"too_short"``, ``"motor_constant"``, ...).
    """

    def __init__(self, column: str, cause: str, message: str) -> None:
        self.column = column
        self.cause = cause
        super().__init__(f"recording, {column}: {message}")


class PoorExcitationError(ItdError, ValueError):
    """The recorded motion does not excite every base parameter: the regressor's condition
    number is above the threshold.

    Attributes:
        condition_number: The (column-normalised) condition number of the base regressor.
        threshold: The largest accepted.
        unidentifiable: Names of the base parameters worst determined (largest share of the
            weakest singular directions).
    """

    def __init__(self, condition_number: float, threshold: float, unidentifiable) -> None:
        self.condition_number = condition_number
        self.threshold = threshold
        self.unidentifiable = tuple(unidentifiable)
        super().__init__(
            f"the recording is poorly exciting: regressor condition number "
            f"{condition_number:.3g} > {threshold:.3g}; not identifiable from it: "
            f"{', '.join(self.unidentifiable)} (record a longer, richer motion, e.g. "
            "the ITD II's itd_pin.robots.itd2.excitation.design_excitation)"
        )


class EstimatorDivergedError(ItdError, RuntimeError):
    """The base-state estimator diverged; the run stops instead of feeding the controller.

    Attributes:
        sensor: The sensor whose data exposed it (``"tracker"`` or ``"imu"``).
        time: [s] when it was detected.
        reason: What failed (covariance not positive definite, innovations gated out, ...).
    """

    def __init__(self, sensor: str, time: float, reason: str) -> None:
        self.sensor = sensor
        self.time = time
        self.reason = reason
        super().__init__(
            f"base-state estimator diverged at t = {time:.4f} s ({sensor}): {reason}; "
            "check the sensor settings (noise, biases, latency) against the filter's model"
        )
