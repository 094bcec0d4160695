"""The paper's scenarios and the studies built on the loop (figures, fidelity, identification)."""
