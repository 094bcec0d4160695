"""Writing a closed chain's description (URDF, MJCF) and the example robots."""
