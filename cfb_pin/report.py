"""``python -m cfb_pin.report``: see :mod:`cfb_pin.cli.report`."""

from .cli.report import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
