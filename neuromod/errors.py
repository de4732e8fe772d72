"""The input-error type of the command line, owned by ``basekit.errors`` (one type for every package)."""

from basekit.errors import InputError

__all__ = ["InputError"]
