"""The one input-error type: every command line turns it into a single line and exit code 2."""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input: a malformed file, field or flag.

    ``str(err)`` is the whole one-line message the user sees, so it names the
    file (when there is one) and the field, e.g.
    ``maps/x.yaml: obstacles[2].r: must be > 0``. ``message`` is the bare
    complaint, for callers that re-raise it under another file or field.
    """

    def __init__(self, message: str, source: str | None = None, field: str | None = None):
        where = ": ".join(str(p) for p in (source, field) if p)
        super().__init__(f"{where}: {message}" if where else message)
        self.message = message
        self.source = source
        self.field = field
