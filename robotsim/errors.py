"""The one exception type that the command line turns into a single line and exit code 2."""

from __future__ import annotations


class RoomError(ValueError):
    """Bad user input for the physical simulation: a malformed map, field or flag.

    ``str(err)`` is the whole message the user sees, so it names the file
    (when there is one) and the field, e.g. ``maps/x.yaml: obstacles[2].r: must be > 0``.
    The name is historical (rooms were the first input); controllers, noise
    presets and CLI flags raise it too, so callers catch one class.
    """

    def __init__(self, message: str, source: str | None = None, field: str | None = None):
        where = ": ".join(str(p) for p in (source, field) if p)
        super().__init__(f"{where}: {message}" if where else message)
        self.message = message
        self.source = source
        self.field = field
