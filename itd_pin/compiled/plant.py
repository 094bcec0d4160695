"""The plant's Runge–Kutta + projection loop in C++ (:class:`CompiledPlantCore`): the steps of
:class:`~itd_pin.simulation.plant.Plant` and ``simulate()``'s closed loop over a block of
samples, on a :class:`~itd_pin.compiled.closed_loop.CompiledClosedLoop`, with the tableau
of a plant integrator (:mod:`itd_pin.numerics.runge_kutta`: the core takes its
coefficients).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from itd_pin._validation import as_float_array
from itd_pin.compiled.closed_loop import CompiledClosedLoop
from itd_pin.compiled.extension import _indices
from itd_pin.exceptions import InvalidInputError
from itd_pin.numerics.formulations import FORMULATIONS
from itd_pin.numerics.runge_kutta import Tableau, integrator


def _butcher(tableau: Tableau) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """A tableau as the core takes it: ``c`` (s,), ``a`` (s, s) strictly lower triangular,
    ``b`` (s,), ``b_denominator``."""
    s = tableau.stages
    a = np.zeros((s, s))
    for i, row in enumerate(tableau.a, start=1):
        a[i, :i] = row
    c = np.array(tableau.c, dtype=float)
    return c, a, np.array(tableau.b, dtype=float), float(tableau.b_denominator)


def _number(value: object, kind: type, name: str) -> int | float:
    """``value`` as an int or float (``kind``), or an InvalidInputError naming it."""
    try:
        return kind(value)
    except (TypeError, ValueError, OverflowError):
        raise InvalidInputError(name, f"expected a number, got {value!r}") from None


class CompiledPlantCore:
    """The plant's Runge–Kutta + projection loop in the compiled core (see ``Plant``).

    Forward dynamics (``constraintDynamics``) of a closed chain whose free-flying
    root is driven along a prescribed motion: a 6-D root-world constraint whose
    desired acceleration is the root's spatial acceleration; a Lie-group (Munthe-Kaas)
    explicit Runge–Kutta of the integrator's tableau, whose coefficients the core takes, with
    the forces held; after every step the projection of ``q`` onto the closures and of ``v``
    onto their tangent space, root held.

    Args:
        model, constraint_models: as :class:`~itd_pin.compiled.closed_loop.CompiledClosedLoop`.
        root_joint: id of the prescribed free-flyer root joint.
        actuated_v: v indices the forces act on.
        step: [s] Runge–Kutta step.
        friction: ``(viscous (n_a,), coulomb (n_a,), smoothing_velocity)`` or ``None``.
        projection_tol, max_drift: [m] as in ``PlantConfig``.
        proximal: ``(accuracy, mu, max_iter)`` of Pinocchio's proximal settings.
        method: a plant integrator's name (:data:`~itd_pin.numerics.runge_kutta.INTEGRATORS`,
            as ``PlantConfig.method``), or a
            :class:`~itd_pin.numerics.runge_kutta.Tableau`.
        formulation: the forward dynamics of each stage (``FORMULATIONS``, as
            ``PlantConfig.formulation``): ``"constraint_dynamics"`` (Pinocchio's
            ``constraintDynamics``, the oracle) or ``"reduced"`` (Maggi's form: ``crba``,
            ``rnea``, the closures' null space and a dof x dof Cholesky).

    Raises:
        InvalidInputError: an unknown ``method`` or a tableau the core refuses (more than 16
            stages), bad indices or friction arrays, a root that is not a free flyer, an
            unknown ``formulation``.
    """

    def __init__(
        self,
        model: pin.Model,
        constraint_models: Iterable[pin.RigidConstraintModel],
        root_joint: int,
        actuated_v: ArrayLike,
        step: float,
        friction: tuple[ArrayLike, ArrayLike, float] | None = None,
        projection_tol: float = 1e-12,
        max_drift: float = 1e-6,
        proximal: tuple[float, float, int] = (1e-14, 1e-12, 1),
        method: str | Tableau = "rk4",
        formulation: str = "constraint_dynamics",
    ) -> None:
        if formulation not in FORMULATIONS:
            raise InvalidInputError(
                "formulation", f"expected one of {', '.join(FORMULATIONS)}, got {formulation!r}"
            )
        tableau = method if isinstance(method, Tableau) else integrator(method)
        root_joint, step = _number(root_joint, int, "root_joint"), _number(step, float, "step")
        projection_tol = _number(projection_tol, float, "projection_tol")
        max_drift = _number(max_drift, float, "max_drift")
        if not isinstance(proximal, (tuple, list)) or len(proximal) != 3:
            raise InvalidInputError(
                "proximal", f"expected (accuracy, mu, max_iter), got {proximal!r}"
            )
        proximal = tuple(
            _number(x, t, "proximal") for x, t in zip(proximal, (float, float, int), strict=True)
        )
        self.chain = CompiledClosedLoop(model, constraint_models)
        self.nq, self.nv = model.nq, model.nv
        act = _indices(actuated_v, "actuated_v", model.nv)
        if friction is None:
            visc, coul, smooth, on = np.zeros(act.size), np.zeros(act.size), 1.0, False
        else:
            visc, coul, smooth = friction
            visc = as_float_array(visc, "viscous", (act.size,))
            coul = as_float_array(coul, "coulomb", (act.size,))
            on = True
        self.n_actuated = act.size
        try:
            self.chain._core.init_plant(
                int(root_joint),
                act,
                visc,
                coul,
                float(smooth),
                on,
                float(step),
                float(projection_tol),
                float(max_drift),
                *map(float, proximal[:2]),
                int(proximal[2]),
                *_butcher(tableau),
            )
        except InvalidInputError as exc:  # the core's checks (src/checks.hpp), by argument
            if exc.argument == "tableau":
                raise InvalidInputError("method", f"{tableau.name!r}: {exc.message}") from None
            raise
        self.chain._core.set_formulation(FORMULATIONS.index(formulation))
        self.formulation = formulation
        self.step = float(step)
        # the raw call, for a caller that allocates and validates once per run (the
        # closed loop): (q, v, forces, root_q, root_v, root_acc, n, Q, V, res) ->
        # (status, steps done, value), as steps() below
        self.steps_into = self.chain._core.steps_into

    def closed_loop_into(self, *args: object) -> tuple[int, int, int, float]:
        """The closed loop of ``simulate()`` (PD + feed-forward + clip, then the steps) over a
        block of samples on this plant, into the caller's arrays (``ClosedLoopCore::closed_loop``
        in ``src/plant.cpp`` says the arguments; the stepping engine,
        :mod:`itd_pin.simulation.engine`, calls it)."""
        return self.chain._core.closed_loop_into(*args)

    def steps(
        self,
        q: np.ndarray,
        v: np.ndarray,
        forces: np.ndarray,
        root_q: np.ndarray,
        root_v: np.ndarray,
        root_acc: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, int, int, float]:
        """``n = len(root_q) // 2`` steps from ``(q, v)`` with ``forces`` held.

        Args:
            q, v: the start state (on the closures). Not re-validated: the caller
                (``Plant``) checks its inputs once per run.
            forces: (n_a,) [N].
            root_q: (2n+1, 7) the root's XYZQUAT on the half-step grid;
            root_v, root_acc: (2n+1, 6) its body twist and spatial acceleration (local).

        Returns:
            ``(Q (k, nq), V (k, nv), residual (k,), status, failed, value)`` with ``k``
            the steps completed; ``status`` 0 when all ``n`` were.
        """
        if not isinstance(root_q, np.ndarray) or root_q.ndim != 2:
            raise InvalidInputError("root_q", "expected a (2 n + 1, 7) array")
        n = (root_q.shape[0] - 1) // 2
        if n < 1:
            raise InvalidInputError(
                "root_q", f"the half-step grid needs 2 n + 1 >= 3 rows, got {root_q.shape[0]}"
            )
        qs, vs, res = np.empty((n, self.nq)), np.empty((n, self.nv)), np.empty(n)
        status, done, value = self.chain._core.steps_into(
            q, v, forces, root_q, root_v, root_acc, n, qs, vs, res
        )
        if done < n:
            qs, vs, res = qs[:done], vs[:done], res[:done]
        return qs, vs, res, status, done, value
