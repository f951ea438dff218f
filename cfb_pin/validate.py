"""``python -m cfb_pin.validate``: see :mod:`cfb_pin.cli.validate`."""

from .cli.validate import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
