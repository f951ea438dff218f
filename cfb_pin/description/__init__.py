"""Robot descriptions in SI units (m, kg, N): URDF and MJCF of a branch and of the antagonistic actuator."""
