"""The filter's correction by a tracker frame: SE(3) innovation, χ² gate, Joseph update.

See the module doc of :mod:`itd_pin.estimation.eskf` (**Correction**) for the equations.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
from scipy.linalg import lapack

from itd_pin.control.sensors import TrackerSamples
from itd_pin.estimation._propagation import N_ERROR
from itd_pin.exceptions import EstimatorDivergedError


class TrackerUpdate:
    """Corrections of a run by its tracker frames; counts the frames used and gated out.

    Args:
        frames: the tracker's frames of the run.
        gate: the χ² (6 dof) threshold on the squared Mahalanobis distance.
        measurement_cov: (6, 6) the frame's noise covariance (base frame).
        lever_arm: (3,) [m] the IMU's origin in the base frame; the IMU frame ``S`` in the
            base frame is ``(Exp3(m), lever_arm)`` with ``m`` the estimated misalignment
            (the frame measures the base).
        gate_timeout: [s] frames gated out for longer than this: diverged.

    Attributes:
        accepted, rejected: frames used / gated out so far.
        last_ok: [s] stamp of the latest frame used (0 before the first).
    """

    def __init__(
        self,
        frames: TrackerSamples,
        gate: float,
        measurement_cov: np.ndarray,
        lever_arm: np.ndarray,
        gate_timeout: float,
    ):
        self.frames, self.gate, self.gate_timeout = frames, gate, gate_timeout
        self.base_cov, self.lever_arm = measurement_cov, np.array(lever_arm, dtype=float)
        self.eye = np.eye(N_ERROR)
        self.H = np.zeros((6, N_ERROR))
        self.rhs = np.empty((6, N_ERROR + 1))
        self.accepted = self.rejected = 0
        self.last_ok = 0.0

    def correct(self, jf: int, t_now: float, R, p, v, b, P) -> tuple:
        """``(R, p, v, b, P)`` corrected by frame ``jf`` (unchanged if gated out).

        Raises:
            EstimatorDivergedError: at ``t_now`` [s]: the innovation or error covariance
                is not positive definite, or frames were gated out for too long.
        """
        frames, H, rhs = self.frames, self.H, self.rhs
        to_imu = pin.SE3(pin.exp3(b[12:15]), self.lever_arm)
        ad = to_imu.inverse().action
        meas_cov = ad @ self.base_cov @ ad.T  # the frame's noise at S
        meas = pin.SE3(frames.pose[jf]) * to_imu
        est = pin.SE3(R, p)
        E = est.actInv(meas)
        y = pin.log6(E).vector
        jlog = pin.Jlog6(E)
        hx = jlog @ E.inverse().action
        H[:, 0:3] = hx[:, :3] @ R.T
        H[:, 6:9] = hx[:, 3:]
        # the true S in B is the estimate turned by Exp3(δm): E = Exp6(ξ) N Exp6((0, -δm))
        H[:, 21:24] = -jlog[:, 3:]
        pht = P @ H.T
        S = H @ pht + meas_cov
        chol, info = lapack.dpotrf(S, lower=1)
        if info != 0:
            raise EstimatorDivergedError(
                "tracker", t_now, "innovation covariance not positive definite"
            )
        rhs[:, :N_ERROR] = pht.T
        rhs[:, N_ERROR] = y
        sol = lapack.dpotrs(chol, rhs, lower=1)[0]
        d2 = float(y @ sol[:, N_ERROR])
        if d2 > self.gate:
            self.rejected += 1
            if frames.time[jf] - self.last_ok > self.gate_timeout:
                raise EstimatorDivergedError(
                    "tracker",
                    t_now,
                    f"frames rejected by the innovation gate for "
                    f"{frames.time[jf] - self.last_ok:.3f} s (Mahalanobis d² = {d2:.3g} > "
                    f"{self.gate:.3g}; gate_timeout {self.gate_timeout:g} s)",
                )
            return R, p, v, b, P
        self.accepted += 1
        self.last_ok = float(frames.time[jf])
        K = sol[:, :N_ERROR].T
        dx = K @ y
        ikh = self.eye - K @ H
        P = ikh @ P @ ikh.T + K @ meas_cov @ K.T
        P = 0.5 * (P + P.T)
        if not (np.diagonal(P) > 0).all():
            raise EstimatorDivergedError(
                "tracker", t_now, "error covariance not positive definite after a correction"
            )
        R = R @ pin.exp3(dx[6:9])
        b = np.r_[b[:12] + dx[9:21], pin.log3(pin.exp3(b[12:15]) @ pin.exp3(dx[21:24]))]
        return R, p + dx[0:3], v + dx[3:6], b, P
