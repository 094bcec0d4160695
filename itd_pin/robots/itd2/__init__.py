"""The ITD II (ICINCO 2007): its parameters, URDF generator, closed forms and ``Robot``."""
