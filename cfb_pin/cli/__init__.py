"""Thin command-line front ends: ``python -m cfb_pin.<command>``.

The commands write figures to files and never open a window, so matplotlib's file-only backend is selected
before any figure module is imported.
"""

import matplotlib

matplotlib.use("Agg")
