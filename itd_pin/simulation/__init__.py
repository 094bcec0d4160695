"""The plant (constrained forward dynamics under a moving root) and the closed-loop run."""
