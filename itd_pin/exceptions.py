"""Exceptions raised by itd-pin.

Every error the package raises on purpose derives from :class:`ItdError`, so
``except itd_pin.ItdError`` catches them all. The subclasses also derive from
the matching built-in (``ValueError``) so that generic handlers keep working.
Each carries the offending data as attributes and says in its message what was
wrong, the value, and the valid range or the fix.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from numpy.typing import ArrayLike


class ItdError(Exception):
    """Base class of every exception raised by itd-pin."""


class InvalidParameterError(ItdError, ValueError):
    """A robot's parameter set has an invalid field: a parametrised robot's own parameters
    (the example robots' specs, :class:`~itd_pin.robots.itd2.RobotParams`, a user's).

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
        aspect: Which of its properties is at fault, or ``None`` (the base motion's
            ``"frequency"``: a caller that set the argument from several inputs, the CLI,
            names the one at fault).
    """

    def __init__(self, argument: str, message: str, *, aspect: str | None = None) -> None:
        self.argument = argument
        self.message = message
        self.aspect = aspect
        if argument.startswith("-"):  # a command-line flag: the CLI's words
            super().__init__(f"{argument}: {message}")
        else:
            super().__init__(f"invalid argument {argument!r}: {message}")


class UnreachablePoseError(ItdError, ValueError):
    """A tool pose cannot be assembled: a part of the chain cannot reach it.

    The chain's own error says which part (the ITD II's:
    :class:`~itd_pin.robots.itd2.errors.StrutUnreachableError`, a strut too short).

    Attributes:
        excess: How far [m] the pose lies beyond that part's reach (positive).
        sample: Index in the batch of the first failing sample, or ``None``
            for an unbatched call.
        reason: A short clause in the chain's own words saying what cannot reach, for a
            caller that reports it inside its own sentence (default: the message).
    """

    def __init__(
        self,
        message: str | int,
        excess: float,
        sample: int | None = None,
        *,
        reason: str | None = None,
    ) -> None:
        self._strut = None
        if not isinstance(message, str):  # the old UnreachablePoseError(strut, excess, sample)
            warnings.warn(
                "UnreachablePoseError(strut, excess, sample) is deprecated: raise "
                "itd_pin.robots.itd2.errors.StrutUnreachableError(strut, excess, sample) "
                "(or UnreachablePoseError(message, excess, sample) for another chain)",
                DeprecationWarning,
                stacklevel=2,
            )
            self._strut = int(message)
            where = "" if sample is None else f" (batch sample {sample})"
            message = (
                f"pose unreachable{where}: part {self._strut} (0-based) is {excess:.6g} m "
                "short of reaching the tool pose"
            )
        self.excess = excess
        self.sample = sample
        self.reason = message if reason is None else reason
        super().__init__(message)

    @property
    def strut(self) -> int | None:
        """Deprecated: the ITD II's strut index; catch
        :class:`~itd_pin.robots.itd2.errors.StrutUnreachableError`, whose field it is."""
        warnings.warn(
            "UnreachablePoseError.strut is the ITD II's: it is a field of "
            "itd_pin.robots.itd2.errors.StrutUnreachableError",
            DeprecationWarning,
            stacklevel=2,
        )
        return self._strut


class SingularityError(ItdError, ValueError):
    """The mechanism is at (or numerically too near) a singular configuration.

    Attributes:
        value: The quantity that came too close to zero (e.g. a singular value).
        threshold: The threshold it was compared with.
        reason: A short clause in the chain's own words saying what is singular, for a
            caller that reports it inside its own sentence (default: the message).
    """

    def __init__(
        self,
        message: str,
        strut: int | None = None,
        value: float = 0.0,
        threshold: float = 0.0,
        *,
        reason: str | None = None,
    ) -> None:
        if strut is not None:
            warnings.warn(
                "SingularityError(strut=...) is deprecated: raise "
                "itd_pin.robots.itd2.errors.StrutSingularityError(message, strut, ...)",
                DeprecationWarning,
                stacklevel=2,
            )
        self._strut = strut
        self.value = value
        self.threshold = threshold
        self.reason = message if reason is None else reason
        super().__init__(message)

    @property
    def strut(self) -> int | None:
        """Deprecated: the ITD II's strut index; catch
        :class:`~itd_pin.robots.itd2.errors.StrutSingularityError`, whose field it is."""
        warnings.warn(
            "SingularityError.strut is the ITD II's: it is a field of "
            "itd_pin.robots.itd2.errors.StrutSingularityError",
            DeprecationWarning,
            stacklevel=2,
        )
        return self._strut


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


class InertialError(UrdfLoopError):
    """A link's inertial parameters are not physical (negative, NaN or infinite mass, an
    inertia that is not positive semi-definite or breaks the triangle inequalities).

    Attributes:
        link: The link's name.
        source: The file (or ``"<urdf string>"``).
        reason: What is wrong, in the file's words.
    """

    def __init__(self, link: str, source: str, reason: str) -> None:
        self.link = link
        self.source = source
        self.reason = reason
        super().__init__(f"{source}: link {link!r}: {reason}")


def _limit_words(unit: str) -> str:
    """How a message names an actuator's position range: ``"its stroke is"`` for a
    prismatic joint (``unit`` ``"m"``), ``"its position limits are"`` otherwise (a revolute
    joint's, in rad)."""
    return "its stroke is" if unit == "m" else "its position limits are"


class StrokeLimitError(ItdError, ValueError):
    """An actuator would have to move past the end of its stroke (its position limits).

    Attributes:
        actuator_index: Index (0-based) of the first offending actuator, in actuator order.
        position: The actuator position it would need [m] (revolute: [rad]).
        stroke: ``(stroke_min, stroke_max)`` of that actuator [m] ([rad]).
        sample: Index in the batch, or ``None`` for an unbatched call.
        actuator: Its joint's name (the message names it), or ``None``.
        unit: ``"m"`` or ``"rad"``, the position's.
        part: What the message calls it: ``"actuator <name>"`` (``"actuator <index>"``
            without a name; the ITD II's
            :class:`~itd_pin.robots.itd2.errors.SliderStrokeError`: ``"slider <index>"``).
    """

    def __init__(
        self,
        actuator_index: int,
        position: float,
        stroke: tuple[float, float],
        sample: int | None = None,
        hint: str = "bring the tool back towards home or pass check_limits=False to compute anyway",
        actuator: str | None = None,
        unit: str = "m",
        *,
        part: str | None = None,
    ) -> None:
        self.actuator_index = actuator_index
        self.position = position
        self.stroke = stroke
        self.sample = sample
        self.actuator = actuator
        self.unit = unit
        if part is None:
            part = f"actuator {actuator_index if actuator is None else actuator}"
        self.part = part
        where = "" if sample is None else f" (batch sample {sample})"
        super().__init__(
            f"outside the workspace{where}: {part} at q = {position:.6g} {unit}, "
            f"{_limit_words(unit)} [{stroke[0]:.6g}, {stroke[1]:.6g}] {unit}; {hint}"
        )

    @property
    def limit_words(self) -> str:
        """How the message names the range, in the joint's terms: ``"its stroke is"``
        (prismatic, :attr:`unit` ``"m"``) or ``"its position limits are"`` (revolute)."""
        return _limit_words(self.unit)

    @property
    def slider(self) -> int:
        """Deprecated alias of :attr:`actuator_index` (the ITD II's word)."""
        warnings.warn(
            "StrokeLimitError.slider is deprecated: use StrokeLimitError.actuator_index",
            DeprecationWarning,
            stacklevel=2,
        )
        return self.actuator_index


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

    def __init__(
        self, message: str, residual: float, iterations: int, q_actuated: ArrayLike | None = None
    ) -> None:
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

    def __init__(
        self, condition_number: float, threshold: float, unidentifiable: Iterable[str]
    ) -> None:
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
