"""Shared fixtures: the default robot, seeded random poses and smooth trajectories, and the
identification's ITD II set-up (its regressor, a heavier plant and its identification),
built once per session for the identification, excitation, CLI and study tests."""

from __future__ import annotations

import os

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, settings

from itd_pin import BodyState, Robot
from itd_pin.identification.regressor import ClosedChainRegressor

# property tests (tests/test_properties.py): a bounded, reproducible run in make test;
# HYPOTHESIS_PROFILE=thorough for a long search
settings.register_profile(
    "make-test",
    max_examples=40,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
settings.register_profile("thorough", max_examples=2000, deadline=None, database=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "make-test"))


@pytest.fixture(scope="session")
def robot() -> Robot:
    return Robot.itd2()


def random_rigid(rng: np.random.Generator, translation: float = 0.5, angle: float = np.pi):
    """A random rigid transform: uniform box translation, random axis-angle rotation."""
    pose = np.eye(4)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    pose[:3, :3] = pin.exp3(axis * rng.uniform(-angle, angle))
    pose[:3, 3] = rng.uniform(-translation, translation, 3)
    return pose


def random_workspace_pose(robot: Robot, rng: np.random.Generator) -> np.ndarray:
    """A tool-in-base pose drawn uniformly from the workspace box."""
    p = robot.params
    u = rng.uniform(-1, 1, 6) * np.r_[p.workspace_translation, p.workspace_rotation]
    pose = p.tool_home_in_base.copy()
    pose[:3, :3] = pose[:3, :3] @ pin.rpy.rpyToMatrix(*u[3:])
    pose[:3, 3] += u[:3]
    return pose


def random_motion_pair(robot: Robot, rng: np.random.Generator, tilt: bool = True):
    """Random tool and base states: moving, rotating, tilted base; tool in the workspace."""
    base_pose = random_rigid(rng) if tilt else np.eye(4)
    tool_pose = base_pose @ random_workspace_pose(robot, rng)
    base = BodyState(
        base_pose, rng.normal(size=6) * [0.2, 0.2, 0.2, 2, 2, 2], rng.normal(size=6) * 5
    )
    tool = BodyState(
        tool_pose, rng.normal(size=6) * [0.1, 0.1, 0.1, 1, 1, 1], rng.normal(size=6) * 3
    )
    return tool, base


class SmoothMotion:
    r"""An analytic rigid motion: p(t) sinusoidal, R(t) = R0 Rz(a(t)) Rx(b(t)).

    Twist and acceleration in the world-aligned convention, exact:
    :math:`\omega = \dot a\, z + \dot b\, R_0 R_z x`, :math:`\dot\omega = \ddot a\, z +
    \ddot b\, R_0 R_z x + \dot a \dot b\, z \times R_0 R_z x` (z = R0 e_z).
    """

    def __init__(
        self, rng: np.random.Generator, p0: np.ndarray, r0: np.ndarray, amp: float, rot_amp: float
    ):
        self.p0, self.r0 = p0, r0
        self.pa = rng.uniform(-amp, amp, 3)
        self.pf = rng.uniform(0.5, 3.0, 3) * 2 * np.pi
        self.pphi = rng.uniform(0, 2 * np.pi, 3)
        self.aa, self.ba = rng.uniform(-rot_amp, rot_amp, 2)
        self.af, self.bf = rng.uniform(0.5, 3.0, 2) * 2 * np.pi

    def _angles(self, t):
        a = self.aa * np.sin(self.af * t)
        b = self.ba * np.sin(self.bf * t + 0.3)
        da = self.aa * self.af * np.cos(self.af * t)
        db = self.ba * self.bf * np.cos(self.bf * t + 0.3)
        dda = -self.aa * self.af**2 * np.sin(self.af * t)
        ddb = -self.ba * self.bf**2 * np.sin(self.bf * t + 0.3)
        return a, b, da, db, dda, ddb

    def pose(self, t: float) -> np.ndarray:
        a, b, *_ = self._angles(t)
        out = np.eye(4)
        out[:3, :3] = self.r0 @ pin.rpy.rpyToMatrix(0, 0, a) @ pin.rpy.rpyToMatrix(b, 0, 0)
        out[:3, 3] = self.p0 + self.pa * np.sin(self.pf * t + self.pphi)
        return out

    def state(self, t: float) -> BodyState:
        a, _, da, db, dda, ddb = self._angles(t)
        z = self.r0[:, 2]
        x = self.r0 @ pin.rpy.rpyToMatrix(0, 0, a)[:, 0]
        w = da * z + db * x
        dw = dda * z + ddb * x + da * db * np.cross(z, x)
        v = self.pa * self.pf * np.cos(self.pf * t + self.pphi)
        acc = -self.pa * self.pf**2 * np.sin(self.pf * t + self.pphi)
        return BodyState(self.pose(t), np.r_[v, w], np.r_[acc, dw])


# ----------------------------------------------------------- identification
# ----------------------------------------------------------- recordings and estimation
@pytest.fixture(scope="session")
def itd_setup():
    from itd_pin import Robot
    from itd_pin.identification.identify import structural_base_parameters

    robot = Robot.itd2()
    reg = ClosedChainRegressor.for_robot(robot)
    q_home = robot.configuration(robot.params.tool_home_in_base)
    return robot, reg, q_home, structural_base_parameters(reg, q_home)


@pytest.fixture(scope="session")
def heavier_plant(itd_setup):
    """The designer's excitation (1 Hz, 5 harmonics) on a plant with masses and inertias
    +20 % and friction on; its true base parameters."""
    from itd_pin import Robot
    from itd_pin.experiments import identification as ex
    from itd_pin.robots.itd2.excitation import design_excitation

    robot, reg, _, base = itd_setup
    exc = design_excitation(robot, reg, base, base_frequency=1.0, harmonics=5, n_grid=30, maxiter=0)
    true, friction = ex.heavier(robot.params, 1.2), ex.plant_friction()
    truth_std = ClosedChainRegressor.for_robot(Robot(true)).standard_parameters(friction=friction)
    return exc, true, friction, base.project(truth_std)


@pytest.fixture(scope="session")
def identified_heavier(itd_setup, heavier_plant):
    """Identification from a noisy 4 s recording of the heavier plant."""
    from itd_pin.experiments import identification as ex
    from itd_pin.identification.identify import identify

    robot, reg, q_home, base = itd_setup
    exc, true, friction, _ = heavier_plant
    rec, _ = ex.record(robot, true, friction, exc.motion, 4.0, seed=1)
    return identify(rec, reg, q_home, base=base)
