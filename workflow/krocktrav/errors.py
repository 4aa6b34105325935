"""The project's own error types: bad input or a failed check, explained in one line.

The CLI prints a `KrockError` as one line naming the file, key or value and what was
expected; any other exception is a bug and keeps its traceback. `KrockError` is a
`ValueError`, so callers that only care about "bad value" can catch that.
"""

from __future__ import annotations

from pathlib import Path


class KrockError(ValueError):
    """Bad input: the message names the file, key or value and what was expected."""


class ConfigError(KrockError):
    """The config is wrong; the message names the key and what was expected."""


class SpecError(KrockError):
    """A map spec is wrong; the message names the file and the field."""

    @classmethod
    def at(cls, spec_path: str | Path, field: str, msg: str) -> SpecError:
        return cls(f"{spec_path}: field '{field}': {msg}")


class DataError(KrockError):
    """A data file is missing, unreadable, corrupt or inconsistent; the message names it."""


class MissingFileError(DataError, FileNotFoundError):
    """An input file does not exist."""


class WriteError(KrockError, OSError):
    """An output could not be written (disk full, I/O error); the message names the file."""

    @classmethod
    def of(
        cls, path: str | Path, why: str, cause: Exception, code: int | None = None
    ) -> WriteError:
        err = cls(f"{path}: could not write: {why} (no partial file was left)")
        # Callers can still tell ENOSPC from EIO.
        err.errno = code if code is not None else getattr(cause, "errno", None)
        return err
