"""``python -m cfb_pin.tolerance``: see :mod:`cfb_pin.cli.tolerance`."""

from .cli.tolerance import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
