"""The plant's one default (issue 24): RK4 at 1 ms, the formulation by where the steps run
(``DEFAULT_FORMULATION``: the reduced form on the compiled plant, constraintDynamics in
Python), the same in the library (``PlantConfig()``) and on the command line."""

from __future__ import annotations

import numpy as np

from itd_pin import motion
from itd_pin.model.chain import ClosedChain
from itd_pin.numerics.formulations import DEFAULT_FORMULATION, FORMULATIONS
from itd_pin.simulation.plant import Plant, PlantConfig
from itd_pin.simulation.plant_config import DEFAULT_STEP


def test_the_compiled_plant_steps_the_reduced_form_python_the_oracle(robot):
    """``PlantConfig()``: the ITD II's compiled plant runs the reduced form (its core set to
    it), its Python plant and a fixed root's run constraintDynamics; a formulation given
    is run as given on either backend."""
    assert PlantConfig().formulation is None
    compiled = Plant(robot, PlantConfig())
    assert compiled.backend == "compiled" and compiled.formulation == "reduced"
    assert compiled.compiled.formulation == "reduced"
    assert compiled.compiled.chain._core.formulation == FORMULATIONS.index("reduced")
    python = Plant(robot, PlantConfig(backend="python"))
    assert python.backend == "python" and python.formulation == "constraint_dynamics"
    fixed = Plant(ClosedChain.example("five-bar"), PlantConfig())
    assert fixed.backend == "python" and fixed.formulation == "constraint_dynamics"
    assert DEFAULT_FORMULATION == {"compiled": "reduced", "python": "constraint_dynamics"}
    for formulation in FORMULATIONS:
        for backend in ("compiled", "python"):
            plant = Plant(robot, PlantConfig(backend=backend, formulation=formulation))
            assert plant.formulation == formulation
    oracle = Plant(robot, PlantConfig(formulation="constraint_dynamics"))
    assert oracle.compiled.chain._core.formulation == FORMULATIONS.index("constraint_dynamics")


def test_the_default_steps_equal_the_reduced_form_given(robot):
    """A closed-loop run on the default plant is, bit for bit, the run on the plant given
    ``formulation="reduced"`` and, to 1e-10 m, the one given constraintDynamics."""
    from itd_pin.simulation.loop import simulate

    base = motion.sine("x", 1e-3, 12.0)
    tool = motion.StaticPose(robot.params.tool_home_in_base)
    runs = {}
    for name, config in (
        ("default", PlantConfig()),
        ("reduced", PlantConfig(formulation="reduced")),
        ("oracle", PlantConfig(formulation="constraint_dynamics")),
    ):
        runs[name] = simulate(robot, base, tool, plant=config, duration=0.3)
    np.testing.assert_array_equal(runs["default"].q, runs["reduced"].q)
    path = runs["default"].tool_in_world[:, :3, 3]
    difference = np.abs(path - runs["oracle"].tool_in_world[:, :3, 3]).max()
    assert 0.0 < difference <= 1e-10  # another formulation, the same path


def test_the_cli_defaults_are_the_librarys():
    """``itd-pin simulate``'s --plant-step, --integrator and --formulation defaults are
    ``PlantConfig()``'s (one default, not two)."""
    from itd_pin.cli import parse_args

    args = parse_args(["simulate"])
    config = PlantConfig()
    assert args.plant_step == config.step == DEFAULT_STEP == 1e-3
    assert args.integrator == config.method == "rk4"
    assert args.formulation is config.formulation is None


def test_the_documents_experiments_name_the_formulation_they_were_computed_with(robot):
    """The committed documents' experiments run ``DOCUMENTS_FORMULATION``
    (constraintDynamics), not the library's default, as they name their step: their
    numbers stay bit for bit what was committed."""
    from itd_pin.experiments import chain_fidelity, fidelity
    from itd_pin.numerics.formulations import DOCUMENTS_FORMULATION

    assert DOCUMENTS_FORMULATION == "constraint_dynamics"
    for kind in ("ideal", "realistic"):
        assert fidelity.plant_config(kind, robot).formulation == DOCUMENTS_FORMULATION
        chain = ClosedChain.example("gough-stewart")
        plant = chain_fidelity.plant(chain, kind)
        assert plant.backend == "compiled" and plant.formulation == DOCUMENTS_FORMULATION


def test_the_default_run_does_not_import_scipy_spatial():
    """A translational sine (the CLI's default stimulus) rotates nothing: the run does not
    import ``scipy.spatial`` (half a second of its first call), and the rotation it
    stands in for is scipy's own matrix for zero angles, to the bit."""
    import subprocess
    import sys

    from scipy.spatial.transform import Rotation

    from itd_pin.motion import _euler

    zero = Rotation.from_euler("ZYX", np.zeros((1, 3))).as_matrix()[0]
    assert _euler._zero_euler().tobytes() == zero.tobytes()
    code = (
        "import io, contextlib, sys\n"
        "from itd_pin.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert main(['simulate', '--duration', '0.01']) == 0\n"
        "print('scipy.spatial' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", out.stderr
