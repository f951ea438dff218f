"""Thin command-line front ends: ``python -m cfb_pin.<command>``."""
