"""The robot-specific layer, above the generic closed-chain core.

``itd2``: the ITD II hexapod of the paper (parameters, URDF generator, closed-form
kinematics and dynamics, the :class:`~itd_pin.robots.itd2.robot.Robot` facade). (The
example robots of ``ClosedChain.example`` need nothing robot-specific: their frozen
parameter sets and generators live in the core, ``itd_pin/description/examples.py``.)
Nothing in the core (``itd_pin.model``, ``dynamics``, ``simulation``, ``control``,
``estimation``, …) imports from here (``tests/test_layering.py``).

Importing this package registers its robots in :mod:`itd_pin.registry` (``"itd2"``)
and the ITD II's identification hooks (:mod:`itd_pin.robots.itd2.identification`): the
registries are the core's, and the core does not know the robots above it.
"""

from itd_pin.registry import register_robot, robot_names
from itd_pin.robots.itd2 import identification as _identification  # noqa: F401  (registers)
from itd_pin.robots.itd2.entry import ITD2

if ITD2.name not in robot_names():  # a reload registers once
    register_robot(ITD2)
