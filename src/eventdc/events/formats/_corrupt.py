"""Third-party libraries' reports of a corrupt file (h5py, rosbags), as one EventDCError naming it."""

from __future__ import annotations

import contextlib
import os
from typing import Iterator

from eventdc.errors import EventDCError


def describe(exc: BaseException) -> str:
    """The first line of an exception's message (library messages can span many), or its type."""
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


@contextlib.contextmanager
def h5_errors(path: str | os.PathLike, what: str = "corrupt HDF5 file") -> Iterator[None]:
    """h5py reports a corrupt file as OSError, RuntimeError, KeyError, ValueError or TypeError, from
    any access (and a damaged object type shows as an AttributeError); turn them into one
    EventDCError naming ``path``."""
    try:
        yield
    except EventDCError:
        raise
    except (OSError, RuntimeError, KeyError, ValueError, TypeError, AttributeError) as exc:
        raise EventDCError(f"{what} ({describe(exc)})", path) from None
