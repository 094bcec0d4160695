"""The sensors of the closed loop, one module per member.

* the base sensing (what the controller plans the base's states from), behind one
  protocol (:mod:`~itd_pin.control.sensing.protocol`) and found by name in one registry
  (:mod:`~itd_pin.control.sensing.registry`, the ``--base-sensing`` choices): the
  measured motion (:mod:`~itd_pin.control.sensing.measured`: ``ideal``, ``measured``),
  the optical tracker (:mod:`~itd_pin.control.sensing.tracker`: ``tracker``) and, above
  this package (it reads these sensors), the estimator (``estimator``, IMU + tracker),
  registered by :mod:`itd_pin.estimation.sensing`, the entry point to every member;
* the IMU (:mod:`~itd_pin.control.sensing.imu`; its named grades
  :mod:`~itd_pin.control.sensing.grades`);
* the actuators' encoders (:mod:`~itd_pin.control.sensing.actuators`).

:mod:`itd_pin.control.sensors` gathers them with the simulation's sensor set
(:class:`~itd_pin.control.sensors.Sensors`). This package's own import loads nothing
(the registry and the IMU's grades are read without Pinocchio: the CLI's ``--help``).
"""
