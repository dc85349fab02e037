"""The one error type the CLI shows as a single line (no traceback)."""

from hydra.errors import CompactHydraException


class CliError(CompactHydraException):
    """A user-facing error: Hydra prints just its message; ``main`` prints ``mpadapt: error: <message>``."""
