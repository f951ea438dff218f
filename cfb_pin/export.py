"""``python -m cfb_pin.export``: see :mod:`cfb_pin.cli.export`."""

from .cli.export import main

__all__ = ["main"]

if __name__ == "__main__":
    raise SystemExit(main())
