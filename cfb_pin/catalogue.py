"""``python -m cfb_pin.catalogue``: see :mod:`cfb_pin.cli.catalogue`."""

from .cli.catalogue import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
