"""Multibody validation of a design (SI): actuator conditions, the branch's quasi-static sweep, energy checks."""
