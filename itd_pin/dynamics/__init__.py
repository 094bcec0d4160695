"""Inverse dynamics of a closed chain: the actuator forces that produce a motion."""
