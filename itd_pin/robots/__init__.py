"""The robot-specific layer, above the generic closed-chain core.

``itd2``: the ITD II hexapod of the paper (parameters, URDF generator, closed-form
kinematics and dynamics, the :class:`~itd_pin.robots.itd2.robot.Robot` facade). (The
example robots of ``ClosedChain.example`` need nothing robot-specific: their frozen
parameter sets and generators live in the core, ``itd_pin/description/examples.py``.)
Nothing in the core (``itd_pin.model``, ``dynamics``, ``simulation``, ``control``,
``estimation``, …) imports from here (``tests/test_layering.py``).
"""
