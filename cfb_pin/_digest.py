"""The one place that hashes: a file's SHA-256, and the short SHA-256 fingerprint of a JSON document."""

from __future__ import annotations

import hashlib
import json
import os

__all__ = ["file_sha256", "json_digest"]


def file_sha256(path: str | os.PathLike) -> str:
    """Hex SHA-256 of the bytes of ``path`` (read in 1 MiB blocks).

    Raises:
        OSError: The file cannot be read.
    """
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def json_digest(document, length: int = 16) -> str:
    """The first ``length`` hex digits of the SHA-256 of ``document`` as JSON with sorted keys.

    ``document`` must be JSON-ready (see :func:`cfb_pin.io.atomic.json_ready`).
    """
    return hashlib.sha256(json.dumps(document, sort_keys=True).encode()).hexdigest()[:length]
