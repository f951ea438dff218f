"""``python -m cfb_pin.optimize``: see :mod:`cfb_pin.cli.optimize`."""

from .cli.optimize import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
