"""The ITD II's own errors: its struts and sliders named in its words.

Each derives from the generic core's error (``except itd_pin.SingularityError`` and friends
keep catching them) and carries the ITD II's fields and its
:attr:`~itd_pin.exceptions.SingularityError.reason`, the clause a caller such as
:func:`~itd_pin.simulation.loop.simulate` puts into its own sentence.
"""

from __future__ import annotations

from itd_pin.exceptions import SingularityError, StrokeLimitError, UnreachablePoseError

STRUT_SINGULARITY = "a strut would lie across its guide (singularity)"
"""The ITD II's reason for a singular pose where a strut is named (across its guide)."""

JACOBIAN_SINGULARITY = "the chain would reach a singular configuration"
"""Its reason where none is (the actuator Jacobian singular)."""


class StrutUnreachableError(UnreachablePoseError):
    """A tool pose of the ITD II cannot be assembled: a strut is too short to reach.

    Its :attr:`strut` names the strut.

    Attributes:
        excess: How far [m] the horizontal slider–tool-joint distance exceeds
            the strut length (positive).
        sample: Index in the batch of the first failing sample, or ``None``
            for an unbatched call.
    """

    def __init__(self, strut: int, excess: float, sample: int | None = None) -> None:
        where = "" if sample is None else f" (batch sample {sample})"
        super().__init__(
            f"pose unreachable{where}: strut {strut} (0-based) is {excess:.6g} m too short "
            "to reach its tool joint from its slider guide; move the tool back towards "
            "its home pose (see RobotParams.workspace_* for the designed range)",
            excess,
            sample,
            reason=f"strut {strut} would be {excess * 1e3:.3g} mm too short",
        )
        self._strut = strut

    @property
    def strut(self) -> int:
        """Index (0-based) of the first strut that cannot reach."""
        return self._strut


class StrutSingularityError(SingularityError):
    """The ITD II at (or numerically too near) a singular pose: a strut across its guide,
    or the actuator Jacobian singular.

    Its :attr:`strut` names the strut (``None``: the Jacobian's).

    Attributes:
        value: The quantity that came too close to zero (e.g. ``r_st,z`` [m]).
        threshold: The threshold it was compared with.
    """

    def __init__(
        self, message: str, strut: int | None = None, value: float = 0.0, threshold: float = 0.0
    ) -> None:
        why = JACOBIAN_SINGULARITY if strut is None else STRUT_SINGULARITY
        super().__init__(message, value=value, threshold=threshold, reason=why)
        self._strut = strut

    @property
    def strut(self) -> int | None:
        """Index (0-based) of the strut concerned, or ``None``."""
        return self._strut


class SliderStrokeError(StrokeLimitError):
    """A slider of the ITD II would have to move past the end of its stroke.

    Its :attr:`slider` (= ``actuator_index``) names the slider.

    Attributes:
        position: The slider position it would need [m].
        stroke: ``(stroke_min, stroke_max)`` of that slider [m].
        sample: Index in the batch, or ``None`` for an unbatched call.
    """

    def __init__(
        self,
        slider: int,
        position: float,
        stroke: tuple[float, float],
        sample: int | None = None,
        hint: str = "bring the tool back towards home or pass check_limits=False to compute anyway",
    ) -> None:
        super().__init__(slider, position, stroke, sample, hint, part=f"slider {slider}")

    @property
    def slider(self) -> int:
        """Index (0-based) of the first offending slider."""
        return self.actuator_index
