"""Hand motions as sums of sinusoids: the paper's stimuli (:func:`sine`), physiological
tremor and voluntary drift."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from itd_pin._validation import as_float_array
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion._euler import _euler_state, _euler_states
from itd_pin.motion.base import AXES, _center
from itd_pin.state import BodyState


@dataclass(frozen=True, eq=False)
class MultiSine:
    """Sum of sinusoids on every axis about a centre pose (the paper's stimuli, tremor, drift).

    ``offset_k(t) = Σ_j amplitude_jk sin(2π f_jk t + phase_jk)`` for the six
    axes ``x, y, z`` [m] (in the centre's axes) and ``rx, ry, rz`` [rad] (zyx
    Euler angles about the centre's orientation); ``j`` runs over components.

    Attributes:
        amplitudes: (6,) or (K, 6) [m, m, m, rad, rad, rad].
        frequencies: same shape [Hz].
        phases: same shape [rad] (zeros if omitted).
        center: (4, 4) centre pose in the world.
    """

    amplitudes: np.ndarray
    frequencies: np.ndarray
    phases: np.ndarray | None = None
    center: np.ndarray | None = None

    def __post_init__(self) -> None:
        amp = np.atleast_2d(as_float_array(self.amplitudes, "amplitudes"))
        if amp.ndim != 2 or amp.shape[1] != 6:
            raise InvalidInputError("amplitudes", f"expected shape (6,) or (K, 6), got {amp.shape}")
        freq = np.atleast_2d(as_float_array(self.frequencies, "frequencies", None))
        phases = (
            np.zeros_like(amp)
            if self.phases is None
            else np.atleast_2d(as_float_array(self.phases, "phases"))
        )
        for name, arr in (("frequencies", freq), ("phases", phases)):
            if arr.shape != amp.shape:
                raise InvalidInputError(
                    name, f"expected shape {amp.shape} like amplitudes, got {arr.shape}"
                )
        if np.any(freq < 0):
            raise InvalidInputError("frequencies", f"must be >= 0 Hz, got {freq.min()}")
        with np.errstate(over="ignore", invalid="ignore"):
            w2 = (2.0 * np.pi * freq) ** 2
            finite = np.isfinite(w2) & np.isfinite(amp * w2)
        if not np.all(finite):
            j, k = np.argwhere(~finite)[0]
            raise InvalidInputError(
                "frequencies",
                f"{freq[j, k]:.3g} Hz with amplitude {amp[j, k]:.3g} gives an acceleration "
                "beyond floating point; give a physical motion",
            )
        object.__setattr__(self, "amplitudes", amp)
        object.__setattr__(self, "frequencies", freq)
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "center", _center(self.center))

    @property
    def max_frequency(self) -> float:
        """[Hz] highest frequency with a non-zero amplitude."""
        active = self.amplitudes != 0
        return float(self.frequencies[active].max()) if np.any(active) else 0.0

    def offsets(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(6,) offset, its first and second time derivatives at ``t``."""
        w = 2.0 * np.pi * self.frequencies
        arg = w * t + self.phases
        s, c = np.sin(arg), np.cos(arg)
        return (
            (self.amplitudes * s).sum(axis=0),
            (self.amplitudes * w * c).sum(axis=0),
            (-self.amplitudes * w**2 * s).sum(axis=0),
        )

    def state(self, t: float) -> BodyState:
        """The body's state at time ``t`` [s]."""
        return _euler_state(self.center, *self.offsets(t))

    def states(self, times: np.ndarray) -> BodyState:
        """:meth:`state` at every one of ``times`` (N,) [s], in one vectorised evaluation."""
        t = np.asarray(times, dtype=float)[:, None, None]
        w = 2.0 * np.pi * self.frequencies
        arg = w * t + self.phases
        s, c = np.sin(arg), np.cos(arg)
        return _euler_states(
            self.center,
            (self.amplitudes * s).sum(axis=1),
            (self.amplitudes * w * c).sum(axis=1),
            (-self.amplitudes * w**2 * s).sum(axis=1),
        )

    def __add__(self, other: MultiSine) -> MultiSine:
        """The sum of two motions about the same centre (components concatenated)."""
        if not isinstance(other, MultiSine) or not np.array_equal(self.center, other.center):
            raise InvalidInputError("other", "only MultiSine motions about the same centre add up")
        return MultiSine(
            np.vstack([self.amplitudes, other.amplitudes]),
            np.vstack([self.frequencies, other.frequencies]),
            np.vstack([self.phases, other.phases]),
            self.center,
        )


DEFAULT_TREMOR_RMS = np.array([100e-6, 100e-6, 20e-6, *np.deg2rad([0.05, 0.05, 0.02])])
"""Default tremor RMS per axis (x, y, z [m]; rx, ry, rz [rad]): 100 µm across the
tool axis, 20 µm along it (literature: 50–250 µm per axis at the hand, far less
along the tool axis); small rotations. An assumption (docs/CONTROL.md)."""


def tremor(
    rms: np.ndarray = DEFAULT_TREMOR_RMS,
    band: tuple[float, float] = (6.0, 12.0),
    components: int = 12,
    seed: int = 0,
    center: np.ndarray | None = None,
) -> MultiSine:
    """Physiological tremor: band-limited noise as a seeded sum of sinusoids.

    Each axis gets ``components`` sinusoids with frequencies uniform in ``band``
    [Hz] and random phases; amplitudes ``rms · sqrt(2 / components)`` give the
    requested RMS per axis (exactly, in the long-time average).

    Raises:
        InvalidInputError: bad band or RMS.
    """
    rms = as_float_array(rms, "rms", (6,))
    if np.any(rms < 0):
        raise InvalidInputError("rms", f"must be >= 0, got {rms}")
    lo, hi = float(band[0]), float(band[1])
    if not (0 < lo < hi):
        raise InvalidInputError("band", f"need 0 < low < high [Hz], got {band}")
    if not isinstance(components, (int, np.integer)) or components < 1:
        raise InvalidInputError("components", f"must be an integer >= 1, got {components!r}")
    rng = np.random.default_rng(seed)
    freq = rng.uniform(lo, hi, (components, 6))
    phases = rng.uniform(0.0, 2.0 * np.pi, (components, 6))
    amp = np.tile(rms * np.sqrt(2.0 / components), (components, 1))
    return MultiSine(amp, freq, phases, center)


DEFAULT_DRIFT_RMS = np.array([1e-3, 1e-3, 1e-3, *np.deg2rad([0.5, 0.5, 0.5])])
"""Default voluntary-motion RMS per axis (1 mm, 0.5°): an assumption (docs/CONTROL.md)."""


def drift(
    amplitude: np.ndarray = DEFAULT_DRIFT_RMS,
    max_frequency: float = 2.0,
    components: int = 4,
    seed: int = 1,
    center: np.ndarray | None = None,
) -> MultiSine:
    """Voluntary motion and drift below ``max_frequency`` [Hz] (seeded sum of sinusoids).

    ``amplitude`` (6,) is the RMS per axis (x, y, z [m]; rx, ry, rz [rad]).
    """
    if not max_frequency > 0:
        raise InvalidInputError("max_frequency", f"must be > 0 Hz, got {max_frequency}")
    return tremor(amplitude, (0.05 * max_frequency, max_frequency), components, seed, center)


def sine(
    axis: str,
    amplitude: float,
    frequency: float,
    phase: float = 0.0,
    center: np.ndarray | None = None,
) -> MultiSine:
    """A single sinusoid on one axis (``x, y, z`` [m] or ``rx, ry, rz`` [rad]).

    Raises:
        InvalidInputError: Unknown axis or negative frequency.
    """
    if axis not in AXES:
        raise InvalidInputError("axis", f"expected one of {AXES}, got {axis!r}")
    k = AXES.index(axis)
    amplitudes, frequencies, phases = np.zeros(6), np.zeros(6), np.zeros(6)
    amplitudes[k], frequencies[k], phases[k] = amplitude, frequency, phase
    return MultiSine(amplitudes, frequencies, phases, center)
