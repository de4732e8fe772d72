"""The one exception type that the command line turns into a single line and exit code 2."""


class InputError(ValueError):
    """Bad user input: a malformed file, field or flag.

    ``str(err)`` is the whole message the user sees, so it names the file
    (when there is one) and the field.
    """

    def __init__(self, message: str, source: str | None = None, field: str | None = None):
        where = ": ".join(p for p in (source, field) if p)
        super().__init__(f"{where}: {message}" if where else message)
        self.source = source
        self.field = field
