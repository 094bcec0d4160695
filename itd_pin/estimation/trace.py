"""What the filter knew at each controller tick, and its consistency checks (errors, NEES)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from itd_pin.control.sensors import Imu, ImuSamples
from itd_pin.estimation._propagation import N_ERROR
from itd_pin.exceptions import InvalidInputError
from itd_pin.motion.base import Motion
from itd_pin.state import BodyState


@dataclass(frozen=True, eq=False)
class EstimatorTrace:
    """What the filter knew at each controller tick (for tests and studies).

    Attributes:
        time: (n,) [s] controller ticks.
        imu_index: (n,) index of the latest IMU sample used at each tick.
        rotation, position, velocity: (n, 3, 3), (n, 3), (n, 3) nominal state of the
            IMU frame at that sample (world).
        accel_bias, gyro_bias: (n, 3) estimated biases (sensor axes).
        covariance: (n, 24, 24) error-state covariance (None unless recorded).
        accepted, rejected: tracker frames used / gated out.
        base: the estimate handed to the controller (batched BodyState at ``time``).
        accel_scale, gyro_scale: (n, 3) estimated scale-factor errors (None: not estimated).
        misalignment: (n, 3) [rad] estimated misalignment, the rotation vector of the sensor
            axes in the base axes (None: not estimated).
    """

    time: np.ndarray
    imu_index: np.ndarray
    rotation: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    accel_bias: np.ndarray
    gyro_bias: np.ndarray
    covariance: np.ndarray
    accepted: int
    rejected: int
    base: BodyState
    accel_scale: np.ndarray | None = None
    gyro_scale: np.ndarray | None = None
    misalignment: np.ndarray | None = None

    def errors(self, motion: Motion, imu: Imu, samples: ImuSamples) -> np.ndarray:
        """(n, 24) true minus estimated error state at each tick's IMU instant.

        The truth: ``samples.truth`` when recorded, else ``motion.state``; the IMU frame's
        attitude is the base's turned by ``imu.misalignment``, its origin at the lever arm;
        the scale factors and the misalignment are ``imu``'s (the unit's own values).
        """
        r = imu.lever_arm
        idx = self.imu_index
        if samples.truth is not None:
            truth = samples.truth[idx]
        else:
            truth = BodyState.stack([motion.state(float(samples.time[i])) for i in idx])
        rot = truth.pose[:, :3, :3]
        r_w = np.einsum("nab,b->na", rot, r)
        mis = pin.exp3(imu.misalignment)
        zero = np.zeros((idx.shape[0], 3))
        w = truth.twist[:, 3:]
        out = np.empty((idx.shape[0], N_ERROR))
        out[:, 0:3] = truth.pose[:, :3, 3] + r_w - self.position
        out[:, 3:6] = truth.twist[:, :3] + np.cross(w, r_w) - self.velocity
        m_hat = zero if self.misalignment is None else self.misalignment
        for k in range(idx.shape[0]):
            out[k, 6:9] = pin.log3(self.rotation[k].T @ rot[k] @ mis)
            out[k, 21:24] = pin.log3(pin.exp3(m_hat[k]).T @ mis)
        out[:, 9:12] = samples.accel_bias[idx] - self.accel_bias
        out[:, 12:15] = samples.gyro_bias[idx] - self.gyro_bias
        out[:, 15:18] = imu.accel_scale - (zero if self.accel_scale is None else self.accel_scale)
        out[:, 18:21] = imu.gyro_scale - (zero if self.gyro_scale is None else self.gyro_scale)
        return out

    def nees(
        self, motion: Motion, imu: Imu, samples: ImuSamples, errors: np.ndarray | None = None
    ) -> np.ndarray:
        """(n,) normalised estimation error squared ``δxᵀ P⁻¹ δx`` (χ², 24 dof if consistent).

        ``errors``: the output of :meth:`errors` when already computed.
        """
        if self.covariance is None:
            raise InvalidInputError("covariance", "the run did not record the covariance")
        e = self.errors(motion, imu, samples) if errors is None else errors
        return np.einsum("na,na->n", e, np.linalg.solve(self.covariance, e[..., None])[..., 0])
