"""Multibody engines in SI units: the Pinocchio loop-closure model, constrained statics and dynamics, MuJoCo."""
