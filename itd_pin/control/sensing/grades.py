"""The IMU's named grades, readable without loading the IMU model (the CLI's ``--imu``
choices: ``--help`` imports no Pinocchio)."""

IMU_GRADES: tuple[str, ...] = ("consumer", "tactical", "ideal")
"""Named IMU grades (``--imu`` on the command line): :meth:`Imu.grade
<itd_pin.control.sensing.imu.Imu.grade>` builds one."""
