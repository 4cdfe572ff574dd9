"""The one exception type users see: a one-line message that names the file and the problem."""

from __future__ import annotations

import os


class EventDCError(ValueError):
    """Bad input or a failed operation, described in one line.

    ``path`` (when known) is prefixed to the message, so every error names the file at fault.
    """

    def __init__(self, message: str, path: str | os.PathLike | None = None):
        self.path = None if path is None else os.fspath(path)
        self.reason = message
        super().__init__(f"{self.path}: {message}" if self.path else message)
