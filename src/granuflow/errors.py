"""Domain exceptions. Each message is one line that says what is wrong and what to do."""


class GranuflowError(Exception):
    """Base class: the CLI prints these as one-line errors and exits non-zero."""

    exit_code = 1


class ConfigError(GranuflowError, ValueError):
    """A config value is missing, of the wrong type or out of range."""

    exit_code = 2


class DeckError(GranuflowError):
    """A rendered deck directory is missing, incomplete or from another version."""


class EngineError(GranuflowError, RuntimeError):
    """LIGGGHTS failed, is missing, or produced a state that cannot be trusted."""


class DumpError(GranuflowError, ValueError):
    """A dump file is truncated or malformed."""


class TableError(GranuflowError, ValueError):
    """A CSV table cannot be read, is empty, ragged, or lacks a column it must have."""
