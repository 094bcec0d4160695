r"""The filter's propagation with the IMU: its quadrature, its history and its two passes.

See the module doc of :mod:`itd_pin.estimation.eskf` (**Propagation**) for the equations.
:class:`ImuHistory` keeps the nominal state and covariance at every IMU sample (a late
tracker frame goes back to its stamp and re-propagates from there) and propagates them
either one sample at a time (:meth:`ImuHistory.propagate`) or, between two corrections,
in one vectorised pass (:meth:`ImuHistory.chain`).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from itd_pin.control.sensors import GRAVITY_WORLD, Imu

N_ERROR = 24
"""Dimension of the error state (δp, δv, δθ, δb_a, δb_g, δs_a, δs_g, δm)."""
N_SENSOR = 15
"""Dimension of the sensor part of the nominal state ``b = (b_a, b_g, s_a, s_g, m)``: biases,
scale-factor errors, misalignment (rotation vector of the sensor axes against the base's)."""


def corrections(b: np.ndarray) -> tuple:
    """``(ba, bg, 1/(1 + s_a), 1/(1 + s_g))`` of the sensor state ``b``: a reading ``r`` of
    the accelerometer is ``(r - ba) * inv_sa`` in the sensor axes (the gyro likewise)."""
    return b[0:3], b[3:6], 1.0 / (1.0 + b[6:9]), 1.0 / (1.0 + b[9:12])


ORDER = 5
"""Samples per integration polynomial (5: quartic; the velocity error of a 12 Hz sine at
1 kHz is then ~2e-9 of its amplitude, so ideal sensors reproduce ideal sensing)."""


def _quadrature(m: int) -> tuple[np.ndarray, np.ndarray]:
    r"""Weights (newest sample first) of :math:`\int_0^1 a\,ds` and :math:`\int_0^1 (1-s)\,a\,ds`
    over the last interval for the polynomial through ``m`` samples at ``s = 1, 0, -1, …``
    (times: ``Δt`` and ``Δt²``)."""
    nodes = 1.0 - np.arange(m, dtype=float)
    basis = np.linalg.inv(np.vander(nodes, increasing=True))  # column k: coefficients of L_k
    powers = np.arange(m)
    mean = (1.0 / (powers + 1)) @ basis
    moment = (1.0 / (powers + 1) - 1.0 / (powers + 2)) @ basis
    return mean, moment


def _integrated_rates(w_meas: np.ndarray, quad: list) -> np.ndarray:
    """(n, 3) [rad/s] the mean rate over each IMU interval ending at sample i (row 0: the
    first reading), from the polynomial through the latest :data:`ORDER` samples."""
    n_imu = w_meas.shape[0]
    w_int = np.empty_like(w_meas)
    w_int[0] = w_meas[0]
    for i in range(1, min(ORDER - 1, n_imu)):
        w_int[i] = quad[i - 1][0] @ w_meas[i::-1][: i + 1]
    if n_imu >= ORDER:
        wr = quad[-1][0]
        w_int[ORDER - 1 :] = sum(wr[k] * w_meas[ORDER - 1 - k : n_imu - k] for k in range(ORDER))
    return w_int


class ImuHistory:
    """The nominal state and error covariance at every IMU sample of a run, and their propagation.

    Args:
        imu: the IMU's configuration (period, noise densities, bias walks).
        accel_noise_floor, gyro_noise_floor: the filter's additions to the white-noise
            densities (:class:`~itd_pin.estimation.eskf.EstimatorConfig`).
        f_meas, w_meas: (n, 3) [m/s^2], [rad/s] the readings of the run.
        start: ``(R, p, v, b, P)`` the state at sample 0 (``b``: the sensor part).

    Attributes:
        R, p, v, b, P, a: (n, …) the stored nominal state, covariance and world
            acceleration ``R_i (f_i - b_a) / (1 + s_a)`` as computed when propagated.
        Q: (24, 24) the process noise of one IMU interval; F: the transition matrix of
            one interval (its constant blocks; :meth:`propagate` fills the others).
    """

    def __init__(
        self,
        imu: Imu,
        accel_noise_floor: float,
        gyro_noise_floor: float,
        f_meas: np.ndarray,
        w_meas: np.ndarray,
        start: tuple,
    ):
        dt = self.dt = imu.period
        n_imu = w_meas.shape[0]
        self.f_meas = f_meas
        R, p, v, b, P = start
        self.R = np.empty((n_imu, 3, 3))
        self.p = np.empty((n_imu, 3))
        self.v = np.empty((n_imu, 3))
        self.b = np.empty((n_imu, N_SENSOR))
        self.P = np.empty((n_imu, N_ERROR, N_ERROR))
        self.store(0, R, p, v, b, P)

        sa = imu.accel_noise_density**2 + accel_noise_floor**2
        sg = imu.gyro_noise_density**2 + gyro_noise_floor**2
        self.q = np.r_[
            np.zeros(3),
            np.full(3, sa * dt),
            np.full(3, sg * dt),
            np.full(3, imu.accel_bias_walk**2 * dt),
            np.full(3, imu.gyro_bias_walk**2 * dt),
            np.zeros(9),  # scale factors and misalignment: constants of the unit
        ]
        self.diag = np.arange(N_ERROR) * (N_ERROR + 1)
        self.Q = np.diag(self.q)
        F = self.F = np.eye(N_ERROR)
        F[0:3, 3:6] = np.eye(3) * dt
        self.g_dt = GRAVITY_WORLD * dt
        self.g_p = GRAVITY_WORLD * (dt * dt / 2.0)
        self.c3, self.c6, self.half_dt = dt * dt / 3.0, dt * dt / 6.0, dt / 2.0

        # rate and acceleration integrated over each IMU interval as the polynomial through
        # the latest ORDER samples (lower order for the first intervals)
        quad = [_quadrature(min(m, ORDER)) for m in range(2, ORDER + 1)]
        self.w_int = _integrated_rates(w_meas, quad)
        self.wv, self.wp = quad[-1][0] * dt, quad[-1][1] * (dt * dt)
        self.a = np.empty((n_imu, 3))
        ba, _, inv_sa, _ = corrections(b)
        self.a[0] = R @ ((f_meas[0] - ba) * inv_sa)

    def store(self, i: int, R, p, v, b, P) -> None:
        """Keep the state and covariance at sample ``i``."""
        self.R[i], self.p[i], self.v[i], self.b[i], self.P[i] = R, p, v, b, P

    def load(self, i: int) -> tuple:
        """``(R, p, v, b, P)`` as stored at sample ``i`` (views of the history)."""
        return self.R[i], self.p[i], self.v[i], self.b[i], self.P[i]

    def sensor_blocks(self, F: np.ndarray, b: np.ndarray) -> None:
        """Fill the blocks of ``F`` (one interval's transition, or a stack) that depend only
        on the sensor state: ``∂δθ/∂δb_g = −Δt/(1 + s_g)``."""
        F[..., 6:9, 12:15] = np.diag(-self.dt * corrections(b)[3])

    def propagate(self, i0: int, i1: int, R, p, v, b, P) -> tuple:
        """``(R, p, v, P)`` propagated sample by sample from ``i0`` to ``i1`` (history kept)."""
        f_meas, w_int, F, h_a = self.f_meas, self.w_int, self.F, self.a
        dt, half_dt, c3, c6 = self.dt, self.half_dt, self.c3, self.c6
        g_dt, g_p, wv, wp = self.g_dt, self.g_p, self.wv, self.wp
        diag, q = self.diag, self.q
        exp3, skew = pin.exp3, pin.skew
        ba, bg, inv_sa, inv_sg = corrections(b)
        self.sensor_blocks(F, b)
        for i in range(i0 + 1, i1 + 1):
            fa0 = (f_meas[i - 1] - ba) * inv_sa
            fa1 = (f_meas[i] - ba) * inv_sa
            w = (w_int[i] - bg) * inv_sg
            dR = exp3(w * dt)
            a0 = R @ fa0
            f_mid = (fa0 + fa1) * -half_dt
            F[3:6, 6:9] = R @ skew(f_mid)
            F[3:6, 9:12] = R * (-dt * inv_sa)
            F[3:6, 15:18] = R * (f_mid * inv_sa)  # ∂δv/∂δs_a = −R diag(f̄) Δt / (1 + s_a)
            F[6:9, 6:9] = dR.T
            F[6:9, 18:21] = np.diag(w * (-dt * inv_sg))  # ∂δθ/∂δs_g = −diag(ω) Δt / (1 + s_g)
            R = R @ dR
            a1 = R @ fa1
            if i >= ORDER - 1:
                older = h_a[i - ORDER + 1 : i - 1]  # a_{i-ORDER+1} .. a_{i-2}, oldest first
                p = p + v * dt + (a1 * wp[0] + a0 * wp[1] + wp[:1:-1] @ older) + g_p
                v = v + (a1 * wv[0] + a0 * wv[1] + wv[:1:-1] @ older) + g_dt
            else:
                p = p + v * dt + a0 * c3 + a1 * c6 + g_p
                v = v + (a0 + a1) * half_dt + g_dt
            P = F @ P @ F.T
            P.flat[diag] += q
            self.R[i], self.p[i], self.v[i], self.P[i], h_a[i] = R, p, v, P, a1
            self.b[i] = b
        return R, p, v, P

    def chain(self, a: int, b: int, R, p, v, sensor, F_const) -> np.ndarray:
        """Propagate the nominal state a -> b in one pass (history a+1..b); the F's
        (``sensor``: the sensor state, held over the pass)."""
        m = b - a
        if m <= 0:
            return np.empty((0, N_ERROR, N_ERROR))
        dt, wv, wp, h_a = self.dt, self.wv, self.wp, self.a
        ba, bg, inv_sa, inv_sg = corrections(sensor)
        w = (self.w_int[a + 1 : b + 1] - bg) * inv_sg
        rv = w * dt
        dRs = np.array([pin.exp3(x) for x in rv])
        # R_{a+k} = R_a dR_1 ... dR_k: an inclusive prefix product in log2(m) batched steps
        prod = np.concatenate([R[None], dRs])
        d = 1
        while d <= m:
            prod[d:] = prod[:-d] @ prod[d:]
            d *= 2
        self.R[a + 1 : b + 1] = prod[1:]
        self.b[a + 1 : b + 1] = sensor
        fa = (self.f_meas[a : b + 1] - ba) * inv_sa
        acc = np.einsum("nab,nb->na", self.R[a : b + 1], fa)
        lo = max(a - (ORDER - 2), 0)
        ext = np.concatenate([h_a[lo : a + 1], acc[1:]])  # the older samples as stored
        dv = acc[1:] * wv[0] + acc[:-1] * wv[1]
        dp = acc[1:] * wp[0] + acc[:-1] * wp[1]
        if a + 1 >= ORDER - 1:  # every step uses the full polynomial: contiguous slices
            for kk in range(2, ORDER):
                older = ext[a + 1 - kk - lo : b + 1 - kk - lo]
                dv += wv[kk] * older
                dp += wp[kk] * older
            return self._finish(a, b, m, v, p, dRs, fa, acc, dv, dp, F_const, w, sensor)
        steps = np.arange(a + 1, b + 1)
        full = steps >= ORDER - 1
        if full.any():
            for kk in range(2, ORDER):
                older = ext[steps[full] - kk - lo]
                dv[full] += wv[kk] * older
                dp[full] += wp[kk] * older
        if not full.all():
            early = ~full
            dv[early] = (acc[1:][early] + acc[:-1][early]) * self.half_dt
            dp[early] = acc[:-1][early] * self.c3 + acc[1:][early] * self.c6
        return self._finish(a, b, m, v, p, dRs, fa, acc, dv, dp, F_const, w, sensor)

    def _finish(self, a, b, m, v, p, dRs, fa, acc, dv, dp, F_const, w, sensor) -> np.ndarray:
        """:meth:`chain`'s velocities, positions and the transition matrices of a+1..b."""
        dt = self.dt
        vs = v + np.cumsum(dv + self.g_dt, axis=0)
        v_prev = np.concatenate([v[None], vs[:-1]])
        self.v[a + 1 : b + 1] = vs
        self.p[a + 1 : b + 1] = p + np.cumsum(v_prev * dt + dp + self.g_p, axis=0)
        self.a[a + 1 : b + 1] = acc[1:]
        Fs = np.repeat(F_const[None], m, axis=0)
        _, _, inv_sa, inv_sg = corrections(sensor)
        self.sensor_blocks(Fs, sensor)
        x = (fa[:-1] + fa[1:]) * -self.half_dt
        sk = np.zeros((m, 3, 3))
        sk[:, 0, 1], sk[:, 0, 2], sk[:, 1, 2] = -x[:, 2], x[:, 1], -x[:, 0]
        sk[:, 1, 0], sk[:, 2, 0], sk[:, 2, 1] = x[:, 2], -x[:, 1], x[:, 0]
        Fs[:, 3:6, 6:9] = np.einsum("nab,nbc->nac", self.R[a:b], sk)
        Fs[:, 3:6, 9:12] = self.R[a:b] * (-dt * inv_sa)
        Fs[:, 3:6, 15:18] = self.R[a:b] * (x * inv_sa)[:, None, :]
        Fs[:, 6:9, 6:9] = dRs.transpose(0, 2, 1)
        ws = w * (-dt * inv_sg)
        Fs[:, 6:9, 18:21] = 0.0
        Fs[:, 6, 18], Fs[:, 7, 19], Fs[:, 8, 20] = ws[:, 0], ws[:, 1], ws[:, 2]
        return Fs
