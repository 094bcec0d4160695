"""The numerical pieces that the compiled core and the Python reference share, below both.

* :mod:`~itd_pin.numerics.force_system`: the closed chain's force balance
  :math:`\\tau = S_a^T F + J_c^T \\lambda + S_r^T w`, its matrix, its solve and its
  solution (:class:`~itd_pin.numerics.force_system.ClosedLoopForces`, what closed-loop
  inverse dynamics returns on either backend);
* :mod:`~itd_pin.numerics.runge_kutta`: the plant's explicit Runge–Kutta tableaux by name
  (:class:`~itd_pin.numerics.runge_kutta.Tableau`, whose coefficients the compiled core
  takes).

They import nothing of the package but its validation and exceptions (no Pinocchio), so
that :mod:`itd_pin.compiled`, :mod:`itd_pin.dynamics` and :mod:`itd_pin.simulation` all
import them and none imports another for them (tests/test_layering.py: the folder graph is
acyclic). Their users' own paths keep them: ``itd_pin.dynamics.forces.ClosedLoopForces``,
``itd_pin.dynamics.closed_loop.force_system``, ``itd_pin.simulation.integrators``.
"""
