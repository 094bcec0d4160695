r"""Error-state Kalman filter on SE(3): the base (housing) state from an IMU and an optical tracker.

(Over 500 lines: the filter and its two passes over one state layout, and the sensing
member that runs it; the propagation and the correction are their own modules.)

**Nominal state** (at the IMU's origin ``S``, docs/ESTIMATION.md): the pose
``T_WS = (R, p)`` on SE(3), the velocity ``v`` of ``S`` in world axes, the
accelerometer and gyroscope biases ``b_a, b_g`` (sensor axes), their scale-factor
errors ``s_a, s_g`` and the misalignment ``m`` (the IMU frame in the base frame is
``T_BS = (Exp3(m), r)``, ``r`` the lever arm). **Error state** (24):
``δx = (δp, δv, δθ, δb_a, δb_g, δs_a, δs_g, δm)`` with ``p = p̂ + δp``,
``v = v̂ + δv``, ``R = R̂ Exp3(δθ)``, ``b = b̂ + δb``, ``s = ŝ + δs``,
``Exp3(m) = Exp3(m̂) Exp3(δm)``. A reading is corrected per axis as
``f = (\tilde f − b_a) / (1 + s_a)`` (the gyro likewise).

**Propagation** with each IMU sample: the rate and the acceleration are
integrated over each interval ``[t_{i-1}, t_i]`` as the polynomial through the
latest :data:`~itd_pin.estimation._propagation.ORDER` samples (Adams–Moulton-like
quadrature, causal; lower order for the first intervals):

.. math::
    R_i = R_{i-1} \operatorname{Exp3}\big((\textstyle\sum_k c_k \tilde\omega_{i-k} - b_g)
    \Delta t\big), \quad a_j = R_j (\tilde f_j - b_a) + g,

    v_i = v_{i-1} + \Delta t \textstyle\sum_k c_k a_{i-k}, \quad
    p_i = p_{i-1} + v_{i-1} \Delta t + \Delta t^2 \textstyle\sum_k d_k a_{i-k},

with ``c_k = ∫_0^1 L_k``, ``d_k = ∫_0^1 (1 − s) L_k`` of the Lagrange basis
(:func:`~itd_pin.estimation._propagation._quadrature`; two samples give the
trapezoid ``c = (½, ½)``, ``d = (⅙, ⅓)``); the error state follows
``δx_i = F δx_{i-1} + w`` with ``∂δv/∂δθ = −R [\bar f]_× Δt``,
``∂δv/∂δb_a = −R Δt / (1 + s_a)``, ``∂δv/∂δs_a = −R diag(\bar f) Δt / (1 + s_a)``,
``∂δθ/∂δθ = Exp3(\bar\omega Δt)^T``, ``∂δθ/∂δb_g = −Δt / (1 + s_g)``,
``∂δθ/∂δs_g = −diag(\bar\omega) Δt / (1 + s_g)`` and
``Q = diag(0, σ_a² Δt, σ_g² Δt, σ_{ba}² Δt, σ_{bg}² Δt, 0)`` (the scale factors and the
misalignment are constants of the unit; their prior: the IMU's ``scale_tolerance`` and
``misalignment_tolerance``).

**Correction** by a tracker frame at its true time stamp ``t_j`` (it arrives
``latency`` later): the filter goes back to its stored state at ``t_j``,
corrects it and re-propagates the buffered IMU samples to the present. The
innovation lives on SE(3): ``y = log6(T̂_WS^{-1} T_WB,meas T_BS)`` with
Jacobian ``H = Jlog6(E) Ad(E^{-1})`` on the pose error ``ξ ≈ (R̂^T δp, δθ)`` and
``−Jlog6(E)`` on ``(0, δm)`` (``T_BS`` the estimated one; the true one is it turned by
``Exp3(δm)``, so ``E = Exp6(ξ) N Exp6(−(0, δm))``, ``N`` the frame's noise)
(Pinocchio's ``log6``, ``Jlog6`` and SE3 actions), Joseph-form covariance
update; a Mahalanobis gate (χ², 6 dof) rejects outliers.

**Output** at each controller tick ``t_k``: the latest state, predicted from
the last IMU instant to ``t_k`` (the IMU latency) with the bias-corrected
acceleration and rate, moved from ``S`` to the base origin (lever arm) and turned to the
base's axes (``R_WB = R Exp3(m̂)^T``), as a
:class:`~itd_pin.state.BodyState` (angular acceleration: second-order backward
difference of the rates, in which the gyro bias cancels).

**Divergence** (covariance not positive definite, frames gated out for longer
than ``gate_timeout``, non-finite readings) raises
:class:`~itd_pin.exceptions.EstimatorDivergedError` naming the sensor and the
time: the controller never receives NaN.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from itd_pin.control.sensors import (
    GRAVITY_WORLD,
    BaseSensing,
    Imu,
    ImuSamples,
    OpticalTracker,
    TrackerSamples,
)
from itd_pin.estimation._correction import TrackerUpdate
from itd_pin.estimation._propagation import N_ERROR, N_SENSOR, ImuHistory, corrections
from itd_pin.estimation.trace import EstimatorTrace
from itd_pin.exceptions import EstimatorDivergedError, InvalidInputError
from itd_pin.motion.base import Motion
from itd_pin.state import BodyState


def _positive(value, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise InvalidInputError(name, f"expected a number, got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise InvalidInputError(name, f"must be a finite number > 0, got {value}")
    return float(value)


@dataclass(frozen=True)
class EstimatorConfig:
    """Settings of the filter (its model of the sensors comes from the sensor configs).

    Attributes:
        initial_position_sigma: [m] σ of the initial (aligned) position.
        initial_velocity_sigma: [m/s] σ of the initial velocity.
        initial_attitude_sigma: [rad] σ of the initial attitude.
        gate_probability: probability of the χ² (6 dof) innovation gate, in (0, 1).
        gate_timeout: [s] frames rejected by the gate for longer than this: diverged.
        measurement_floor: [m], [rad] σ added to the tracker's noise (keeps the
            innovation covariance positive definite with an ideal tracker).
        accel_noise_floor: [m/s^2/sqrt(Hz)] added to the IMU's white-noise density
            in the filter's model: covers the integration's own error (the
            trapezoid rule's ``(ω Δt)²/12`` relative velocity error).
        gyro_noise_floor: [rad/s/sqrt(Hz)] the same for the gyroscope.
        angular_acceleration_window: number of gyro samples (>= 3) of the quadratic
            least-squares fit whose slope at the newest sample is the angular
            acceleration (noise gain falls with the window, lag stays zero for a
            quadratic rate; 9 samples: 8 ms at 1 kHz).
    """

    initial_position_sigma: float = 1e-3
    initial_velocity_sigma: float = 10e-3
    initial_attitude_sigma: float = 1e-3
    gate_probability: float = 0.9999
    gate_timeout: float = 0.1
    measurement_floor: float = 1e-9
    accel_noise_floor: float = 0.0
    gyro_noise_floor: float = 0.0
    angular_acceleration_window: int = 9

    def __post_init__(self) -> None:
        for name in (
            "initial_position_sigma",
            "initial_velocity_sigma",
            "initial_attitude_sigma",
            "gate_timeout",
            "measurement_floor",
        ):
            _positive(getattr(self, name), name)
        for name in ("accel_noise_floor", "gyro_noise_floor"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (
                isinstance(value, (int, float)) and np.isfinite(value) and value >= 0
            ):
                raise InvalidInputError(name, f"must be a finite number >= 0, got {value!r}")
        win = self.angular_acceleration_window
        if isinstance(win, bool) or not isinstance(win, (int, np.integer)) or win < 3:
            raise InvalidInputError(
                "angular_acceleration_window", f"must be an integer >= 3, got {win!r}"
            )
        p = _positive(self.gate_probability, "gate_probability")
        if p >= 1.0:
            raise InvalidInputError("gate_probability", f"must lie in (0, 1), got {p}")

    @classmethod
    def ideal(cls) -> EstimatorConfig:
        """For ideal sensors: a start known to 1 nm / 1 nm/s / 1 nrad, an exact tracker
        (floor 1e-12) trusted over the integration (floors 1e-3 m/s²/√Hz, 1e-3 rad/s/√Hz)."""
        return cls(
            initial_position_sigma=1e-9,
            initial_velocity_sigma=1e-9,
            initial_attitude_sigma=1e-9,
            measurement_floor=1e-12,
            accel_noise_floor=1e-3,
            gyro_noise_floor=1e-3,
        )


def _end_slope_weights(m: int) -> np.ndarray:
    """(m,) weights of samples newest-first giving the slope (per sample) at the newest one
    of their least-squares line (m = 2) or parabola (m >= 3)."""
    t = -np.arange(m, dtype=float)
    vander = np.column_stack([np.ones(m), t] + ([t * t] if m >= 3 else []))
    return np.linalg.pinv(vander)[1]


def _check_readings(imu: ImuSamples, frames: TrackerSamples) -> None:
    """Raise :class:`~itd_pin.exceptions.EstimatorDivergedError` at the first non-finite
    IMU reading or tracker pose."""
    f_meas, w_meas = imu.specific_force, imu.angular_rate
    bad = ~(np.isfinite(f_meas).all(axis=1) & np.isfinite(w_meas).all(axis=1))
    if bad.any():
        i = int(np.argmax(bad))
        raise EstimatorDivergedError("imu", float(imu.time[i]), "non-finite reading")
    if not np.isfinite(frames.pose).all():
        j = int(np.argmax(~np.isfinite(frames.pose).all(axis=(1, 2))))
        raise EstimatorDivergedError("tracker", float(frames.arrival[j]), "non-finite pose")


class _TickRecord:
    """What the filter knew at each of ``n`` controller ticks (filled by a pass): the IMU
    sample ``i``, the nominal state ``R, p, v, b`` there (``b``: biases, scale factors,
    misalignment), the covariance ``P`` (None unless recorded)."""

    def __init__(self, n: int, record_covariance: bool):
        self.R = np.empty((n, 3, 3))
        self.p = np.empty((n, 3))
        self.v = np.empty((n, 3))
        self.b = np.empty((n, N_SENSOR))
        self.P = np.empty((n, N_ERROR, N_ERROR)) if record_covariance else None
        self.i = np.empty(n, dtype=int)


class BaseStateFilter:
    """The error-state Kalman filter (see the module doc).

    Args:
        imu: the IMU's configuration: its noise model, and the tolerances of the
            scale-factor errors and the misalignment (``scale_tolerance``,
            ``misalignment_tolerance``: the filter's prior on them; it does not know the
            unit's own values, which it estimates).
        tracker: the tracker's configuration (its noise model).
        config: :class:`EstimatorConfig`.
    """

    def __init__(
        self, imu: Imu, tracker: OpticalTracker, config: EstimatorConfig | None = None
    ) -> None:
        if not isinstance(imu, Imu) or not isinstance(tracker, OpticalTracker):
            raise InvalidInputError("imu/tracker", "expected an Imu and an OpticalTracker")
        self.imu, self.tracker = imu, tracker
        self.config = config or EstimatorConfig()
        if not isinstance(self.config, EstimatorConfig):
            raise InvalidInputError("config", "expected an EstimatorConfig")
        from scipy.stats import chi2

        self.gate = float(chi2.ppf(self.config.gate_probability, 6))
        floor = self.config.measurement_floor
        cov = np.diag(
            np.r_[
                np.full(3, tracker.position_noise**2 + floor**2),
                np.full(3, tracker.orientation_noise**2 + floor**2),
            ]
        )
        # the frame measures the base; the filter's pose is the IMU frame S = B · (Exp3(m), r)
        # with m the estimated misalignment (the tracker update maps the noise to S)
        self.measurement_cov = cov

    def initial_covariance(self) -> np.ndarray:
        """(24, 24) the start: alignment σ's, the IMU's turn-on bias σ's and its scale and
        misalignment tolerances. The start's attitude is the tracker's (the base's): the IMU
        frame's is off by the misalignment, so ``δθ = δθ_B + δm`` (variance
        ``σ_θ² + σ_m²``, covariance with ``δm``: ``σ_m²``)."""
        c, imu, tiny = self.config, self.imu, 1e-12
        sm2 = max(imu.misalignment_tolerance, tiny) ** 2
        P = np.diag(
            np.r_[
                np.full(3, c.initial_position_sigma**2),
                np.full(3, c.initial_velocity_sigma**2),
                np.full(3, c.initial_attitude_sigma**2 + sm2),
                np.full(3, max(imu.accel_bias_turn_on, tiny) ** 2),
                np.full(3, max(imu.gyro_bias_turn_on, tiny) ** 2),
                np.full(6, max(imu.scale_tolerance, tiny) ** 2),
                np.full(3, sm2),
            ]
        )
        P[6:9, 21:24] = P[21:24, 6:9] = np.eye(3) * sm2
        return P

    def run(
        self,
        imu: ImuSamples,
        frames: TrackerSamples,
        ticks: np.ndarray,
        start: BodyState,
        rng: np.random.Generator,
        record_covariance: bool = True,
        sequential: bool | None = None,
    ) -> EstimatorTrace:
        """Filter a whole run; the estimate at each controller tick.

        Args:
            imu: the IMU's readings over the run.
            frames: the tracker's frames.
            ticks: (n,) [s] controller instants (on the IMU grid).
            start: the true base state at t = 0; the filter starts from it plus
                an error drawn from its initial covariance (alignment).
            rng: the random generator of that draw.
            record_covariance: keep the error covariance at every tick (for NEES);
                without it only the covariances the corrections need are propagated.
            sequential: run in real-time order, tick by tick (propagate each new
                IMU sample; at a late frame go back, correct, re-propagate). The
                default does the same arithmetic event by event: between two
                corrections the chain of IMU samples is propagated in one
                vectorised pass (the IMU readings of a run are known in advance),
                and the two agree to rounding (tested). ``None``: the faster for
                these sensors (event by event unless the frames come less than
                8 IMU samples apart, latency included).

        Raises:
            EstimatorDivergedError: see the module doc.
        """
        _check_readings(imu, frames)
        f_meas, w_meas = imu.specific_force, imu.angular_rate
        state = self._initial_state(start, rng)
        c = self.config
        hist = ImuHistory(self.imu, c.accel_noise_floor, c.gyro_noise_floor, f_meas, w_meas, state)
        update = TrackerUpdate(
            frames, self.gate, self.measurement_cov, self.imu.lever_arm, c.gate_timeout
        )
        ticks = np.asarray(ticks, dtype=float)
        rec = _TickRecord(ticks.shape[0], record_covariance)
        # the frames in arrival order, each with the IMU sample of its true stamp
        order = [jf for jf in np.argsort(frames.arrival, kind="stable") if frames.valid[jf]]
        frame_idx = np.round(frames.time / self.imu.period).astype(int)
        if sequential is None:
            sequential = (1.0 / self.tracker.rate + self.tracker.latency) < 8 * self.imu.period
        passes = self._run_sequential if sequential else self._run_events
        passes(hist, update, state, ticks, rec, order, frame_idx)
        base = self._output(ticks, rec.i, rec.R, rec.p, rec.v, rec.b, f_meas, w_meas, imu.time)
        return EstimatorTrace(
            ticks,
            rec.i,
            rec.R,
            rec.p,
            rec.v,
            rec.b[:, 0:3],
            rec.b[:, 3:6],
            rec.P,
            update.accepted,
            update.rejected,
            base,
            accel_scale=rec.b[:, 6:9],
            gyro_scale=rec.b[:, 9:12],
            misalignment=rec.b[:, 12:15],
        )

    def _initial_state(self, start: BodyState, rng: np.random.Generator) -> tuple:
        """``(R, p, v, b, P)`` at S: the aligned start (the base's truth plus a draw from
        the alignment σ's; sensor state zero)."""
        c = self.config
        P = self.initial_covariance()
        r_b = self.imu.lever_arm
        rot0 = start.pose[:3, :3]
        w0 = start.twist[3:]
        r_w = rot0 @ r_b
        p = start.pose[:3, 3] + r_w
        v = start.twist[:3] + pin.skew(w0) @ r_w
        sigma = np.repeat(
            [c.initial_position_sigma, c.initial_velocity_sigma, c.initial_attitude_sigma], 3
        )
        draw = sigma * rng.standard_normal(9)
        p = p + draw[0:3]
        v = v + draw[3:6]
        R = rot0 @ pin.exp3(draw[6:9])
        return R, p, v, np.zeros(N_SENSOR), P

    def _tick_samples(self, t) -> np.ndarray:
        """The latest IMU sample at controller instant(s) ``t`` [s] (the IMU's latency)."""
        dt, lat = self.imu.period, self.imu.latency
        return np.floor((t - lat) / dt + 1e-9)

    def _run_sequential(self, hist, update, state, ticks, rec, order, frame_idx) -> None:
        """Tick by tick in real-time order: propagate each new IMU sample; at a late frame
        go back to its stamp, correct, re-propagate to the present."""
        R, p, v, b, P = state
        frames, n_imu = update.frames, hist.R.shape[0]
        nxt = 0
        cur = at = 0  # latest IMU sample propagated; latest corrected
        for k in range(ticks.shape[0]):
            t = ticks[k]
            target = min(max(int(self._tick_samples(t)), 0), n_imu - 1)
            if target > cur:
                R, p, v, P = hist.propagate(cur, target, R, p, v, b, P)
                cur = target
            # late frames at their true stamps: back to the stored state, correct, re-propagate
            first = True
            while nxt < len(order):
                jf = order[nxt]
                j = int(frame_idx[jf])
                if frames.arrival[jf] > t + 1e-12 or j > cur:
                    break
                if first or j < at:
                    R, p, v, b, P = hist.load(j)
                elif j > at:
                    R, p, v, P = hist.propagate(at, j, R, p, v, b, P)
                at = j
                first = False
                R, p, v, b, P = update.correct(jf, float(t), R, p, v, b, P)
                hist.store(j, R, p, v, b, P)
                nxt += 1
            if not first and at < cur:
                R, p, v, P = hist.propagate(at, cur, R, p, v, b, P)
            rec.R[k], rec.p[k], rec.v[k], rec.b[k], rec.i[k] = R, p, v, b, cur
            if rec.P is not None:
                rec.P[k] = P

    def _run_events(self, hist, update, state, ticks, rec, order, frame_idx) -> None:
        """Event by event: between two corrections, one vectorised pass over the IMU chain
        (the same arithmetic as :meth:`_run_sequential`)."""
        R, p, v, b, P = state
        frames, n_imu, n = update.frames, hist.R.shape[0], ticks.shape[0]
        tick_idx = self._tick_samples(ticks).astype(int)
        tick_idx = np.minimum(np.maximum(tick_idx, 0), n_imu - 1)
        events = []
        for jf in order:  # a frame is used at its arrival, once its stamp is propagated
            j = int(frame_idx[jf])
            k = int(np.searchsorted(ticks, frames.arrival[jf] - 1e-12))
            k = max(k, int(np.searchsorted(tick_idx, j)))
            if k < n:
                events.append((k, j, jf))
        events.sort(key=lambda e: e[0])
        F_const, Q = hist.F.copy(), hist.Q
        anchor, kt = 0, 0
        for k_e, j, jf in [*events, (n, None, None)]:
            i_max = int(tick_idx[min(k_e, n - 1)])
            Fs = hist.chain(anchor, i_max, R, p, v, b, F_const)
            need = tick_idx[kt:k_e] if rec.P is not None else tick_idx[:0]
            upto = max(int(need.max()) if need.size else anchor, j if j is not None else anchor)
            Ps = np.empty((upto - anchor + 1, N_ERROR, N_ERROR))  # P at anchor .. upto
            Ps[0] = Pc = P
            FsT = Fs.transpose(0, 2, 1)
            for i in range(1, upto - anchor + 1):
                Pc = Fs[i - 1] @ Pc @ FsT[i - 1] + Q  # Q: diagonal, so + 0.0 elsewhere
                Ps[i] = Pc
            sel = tick_idx[kt:k_e]
            rec.R[kt:k_e], rec.p[kt:k_e], rec.v[kt:k_e] = hist.R[sel], hist.p[sel], hist.v[sel]
            rec.b[kt:k_e], rec.i[kt:k_e] = b, sel
            if rec.P is not None:
                rec.P[kt:k_e] = Ps[sel - anchor]
            kt = k_e
            if j is None:
                break
            R, p, v, b, P = update.correct(
                jf, float(ticks[k_e]), hist.R[j], hist.p[j], hist.v[j], b, Ps[j - anchor]
            )
            hist.R[j], hist.p[j], hist.v[j] = R, p, v
            anchor = j

    def _output(self, ticks, idx, rot, pos, vel, b, f_meas, w_meas, imu_time) -> BodyState:
        """The base states at the ticks, predicted from each tick's IMU instant (vectorised;
        ``b``: (n, 15) the sensor state at each tick)."""
        dt = self.imu.period
        n = ticks.shape[0]
        # angular acceleration: slope at the newest sample of a quadratic least-squares
        # fit over the last `window` rates (end-point Savitzky-Golay; the bias cancels)
        win = self.config.angular_acceleration_window
        dw_body = np.zeros((n, 3))
        for m in range(2, win + 1):
            sel = (idx + 1 == m) if m < win else (idx + 1 >= win)
            if not sel.any():
                continue
            weights = _end_slope_weights(m) / dt
            stack = np.stack([w_meas[idx[sel] - j] for j in range(m)], axis=1)  # newest first
            dw_body[sel] = np.einsum("j,njc->nc", weights, stack)
        h = ticks - imu_time[idx]
        ba, bg, inv_sa, inv_sg = corrections(b.T)
        w_body = (w_meas[idx] - bg.T) * inv_sg.T
        omega = np.einsum("nab,nb->na", rot, w_body)
        alpha = np.einsum("nab,nb->na", rot, dw_body * inv_sg.T)
        acc = np.einsum("nab,nb->na", rot, (f_meas[idx] - ba.T) * inv_sa.T) + GRAVITY_WORLD
        rotvec = omega * h[:, None] + alpha * (h * h / 2.0)[:, None]
        rot_out = np.array([pin.exp3(rv) @ r for rv, r in zip(rotvec, rot, strict=True)])
        pos_out = pos + vel * h[:, None] + acc * (h * h / 2.0)[:, None]
        vel_out = vel + acc * h[:, None]
        omega_out = omega + alpha * h[:, None]
        # the base's axes: the IMU's turned back by the estimated misalignment
        rot_base = np.array([r @ pin.exp3(m).T for r, m in zip(rot_out, b[:, 12:15], strict=True)])
        r_w = np.einsum("nab,b->na", rot_base, self.imu.lever_arm)
        w_r = np.cross(omega_out, r_w)
        pose = np.repeat(np.eye(4)[None], ticks.shape[0], axis=0)
        pose[:, :3, :3] = rot_base
        pose[:, :3, 3] = pos_out - r_w
        twist = np.column_stack([vel_out - w_r, omega_out])
        accel = np.column_stack([acc - np.cross(alpha, r_w) - np.cross(omega_out, w_r), alpha])
        if not (np.isfinite(pose).all() and np.isfinite(twist).all() and np.isfinite(accel).all()):
            k = int(np.argmax(~(np.isfinite(twist).all(axis=1) & np.isfinite(accel).all(axis=1))))
            raise EstimatorDivergedError("imu", float(ticks[k]), "non-finite estimate")
        return BodyState(pose, twist, accel)


@dataclass(frozen=True, eq=False)
class EstimatedBase(BaseSensing):
    """Base sensing by the estimator (the ``estimator`` choice): IMU + tracker + filter.

    ``measure(motion, times, rng)`` simulates both sensors over the run, filters
    them, and returns the base states the controller plans from.
    """

    imu: Imu = field(default_factory=Imu.tactical)
    tracker: OpticalTracker = field(default_factory=OpticalTracker)
    config: EstimatorConfig = field(default_factory=EstimatorConfig)

    def __post_init__(self) -> None:
        BaseStateFilter(self.imu, self.tracker, self.config)  # validates the combination

    def estimate(
        self,
        motion: Motion,
        times: np.ndarray,
        rng: np.random.Generator,
        record_covariance: bool = True,
    ) -> tuple[EstimatorTrace, ImuSamples, TrackerSamples]:
        """``(trace, imu_samples, tracker_frames)`` of a run at the controller ``times`` [s].

        Raises:
            InvalidInputError: the controller sample is not a multiple of the IMU
                period, or the tracker's latency is not below the run's duration.
            EstimatorDivergedError: the filter diverged.
        """
        times = np.asarray(times, dtype=float)
        duration = float(times[-1])
        self.tracker.check_run(duration)
        period = self.imu.period
        if times.shape[0] > 1:
            ts = float(times[1] - times[0])
            ratio = ts / period
            if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
                raise InvalidInputError(
                    "imu_rate",
                    f"{self.imu.rate:g} Hz: the controller sample {ts:g} s must be a "
                    f"multiple of the IMU period {period:g} s",
                )
        samples = self.imu.measure(motion, duration, rng)
        frames = self.tracker.measure(motion, duration, period, rng)
        filt = BaseStateFilter(self.imu, self.tracker, self.config)
        trace = filt.run(samples, frames, times, motion.state(0.0), rng, record_covariance)
        return trace, samples, frames

    def measure(self, motion: Motion, times: np.ndarray, rng: np.random.Generator) -> BodyState:
        """Estimated base states (batched) at the controller ``times`` [s]."""
        return self.estimate(motion, times, rng, record_covariance=False)[0].base

    def settings(self) -> dict:
        """JSON-serialisable description (``--base-sensing estimator``)."""
        return {
            "kind": "estimator",
            "imu": self.imu.settings(),
            "tracker": self.tracker.settings(),
            "filter": dict(self.config.__dict__),
        }
