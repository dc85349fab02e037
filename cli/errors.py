"""The one error type the CLI shows as a single line (no traceback)."""


class CliError(Exception):
    """A user-facing error: ``main`` prints ``mpadapt: error: <message>`` and exits with ``code``.

    ``code`` is 2 for bad input (a config value, a path, an option) and 1 for a
    failure while working (an unreachable cluster, a read-only store).  Inside
    ``mpadapt run``, Hydra re-raises it (``HYDRA_FULL_ERROR=1``) and ``main``
    prints it; it does not derive from Hydra's exceptions, so that commands
    which never start Hydra (``ls``, ``verify``) do not import it.
    """

    def __init__(self, message, code=2):
        super().__init__(message)
        self.code = code

    def __reduce__(self):  # keeps ``code`` when a launcher's worker sends it back
        return (type(self), (str(self), self.code))

    @property
    def line(self):
        """str: the line shown to the user."""
        return f"mpadapt: error: {self}"
