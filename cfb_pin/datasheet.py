"""``python -m cfb_pin.datasheet``: see :mod:`cfb_pin.cli.datasheet`."""

from .cli.datasheet import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
