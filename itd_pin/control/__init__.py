"""The controller (PD servo plus feed-forward) and the sensors it reads."""
