"""The closed-chain model: a Pinocchio model and its loop closures (URDF, MJCF, extended URDF)."""
