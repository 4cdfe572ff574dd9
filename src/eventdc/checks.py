"""Number checks shared by the command line (argparse types) and the run config's schema.

Light on purpose (no numpy, torch): ``eventdc --help`` builds its parser from these. A check names
what it checked (the flag or the config key) and the range, and refuses NaN and infinities.
"""

from __future__ import annotations

import argparse
import math
import re
from typing import Any, Callable


def check_number(value: Any, name: str, kind: type = float, low: float | None = None,
                 high: float | None = None, low_open: bool = False, high_open: bool = False) -> int | float:
    """``value`` as ``kind`` (int or float) if it is finite and within the bounds, else a ``ValueError``
    whose message names ``name``. Bools are not numbers here; an int-valued float passes as int."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{name} must be {_describe(kind, low, high, low_open, high_open)}, got {value!r}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be {_describe(kind, low, high, low_open, high_open)}, got {value}")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise ValueError(f"{name} must be an integer, got {value}")
        value = int(value)
    else:
        value = float(value)
    too_low = low is not None and (value <= low if low_open else value < low)
    too_high = high is not None and (value >= high if high_open else value > high)
    if too_low or too_high:
        raise ValueError(f"{name} must be {_describe(kind, low, high, low_open, high_open)}, got {value}")
    return value


def _describe(kind: type, low, high, low_open: bool, high_open: bool) -> str:
    what = "an integer" if kind is int else "a finite number"
    if low is not None and high is not None:
        return f"{what} in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    if low is not None:
        return f"{what} {'>' if low_open else '>='} {low:g}"
    if high is not None:
        return f"{what} {'<' if high_open else '<='} {high:g}"
    return what


def number(kind: type = float, low: float | None = None, high: float | None = None,
           low_open: bool = False, high_open: bool = False) -> Callable[[str], int | float]:
    """An argparse ``type=``: parses the text and checks it with :func:`check_number`."""
    def parse(text: str) -> int | float:
        try:
            value = int(text) if kind is int else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be {_describe(kind, low, high, low_open, high_open)}, got {text!r}") from None
        try:
            return check_number(value, "value", kind, low, high, low_open, high_open)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix("value ")) from None
    parse.__name__ = "integer" if kind is int else "number"  # what argparse calls it in messages
    return parse


# The argparse types the commands use.
positive_int = number(int, 1)
nonneg_int = number(int, 0)
any_int = number(int)
positive_float = number(float, 0, low_open=True)
nonneg_float = number(float, 0)


def size_wxh(text: str) -> tuple[int, int]:
    """``"320x256"`` -> (width, height), both positive (an argparse type)."""
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"size {text!r} is not WIDTHxHEIGHT in pixels (e.g. 320x256)") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"size {text!r} must be positive")
    return w, h


class _WindowAction(argparse.Action):
    def __call__(self, parser, namespace, values, option_string=None):
        if values[1] <= values[0]:
            parser.error(f"argument {option_string}: END must be after START, got {values[0]} {values[1]}")
        setattr(namespace, self.dest, list(values))


def add_window_argument(p: argparse.ArgumentParser, default: tuple[int, int] | None = (-15000, 15000),
                        relative_to: str = "each image's time") -> None:
    """``--window-us START END``: the event window in µs relative to ``relative_to``, END > START."""
    shown = f" (default {default[0]} {default[1]})" if default else ""
    p.add_argument("--window-us", type=any_int, nargs=2, default=list(default) if default else None,
                   metavar=("START", "END"), action=_WindowAction,
                   help=f"event window in µs relative to {relative_to}{shown}")


# -- keyword options of a registered factory (models, datasets) ----------------------------------
_SIMPLE = {"int": (int,), "float": (int, float), "bool": (bool,), "str": (str,), "None": (type(None),)}


def _accepted_types(annotation: Any) -> tuple[type, ...] | None:
    """The types an annotation (a string under ``from __future__ import annotations``) allows, or
    None where it is not made of int, float, bool, str, None and tuple/list/Sequence[...] alone."""
    if not isinstance(annotation, str):
        annotation = getattr(annotation, "__name__", None)
        if annotation is None:
            return None
    kinds: tuple[type, ...] = ()
    for part in (p.strip() for p in annotation.split("|")):
        if part in _SIMPLE:
            kinds += _SIMPLE[part]
        elif re.fullmatch(r"(tuple|list|Sequence)\[[\w, .]*\]", part):
            kinds += (tuple, list)
        else:
            return None
    return kinds


def check_options(signature_of: Callable, options: dict[str, Any], what: str, hint: str = "") -> None:
    """Refuse, as one EventDCError naming ``what``, options that ``signature_of`` (a function, class
    or dataclass) does not take, and values its annotations rule out (where they are plain: int,
    float, bool, str, None, tuple/list[...]; an int passes for a float, a list for a tuple). What
    the factory raises afterwards is its own: a bug in it shows as one, with its traceback."""
    import inspect

    from eventdc.errors import EventDCError

    params = inspect.signature(signature_of).parameters
    if any(p.kind is p.VAR_KEYWORD for p in params.values()):
        return  # it takes anything: it checks its options itself
    named = {n: p for n, p in params.items() if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}
    suffix = f" ({hint})" if hint else ""
    unknown = sorted(set(options) - set(named))
    if unknown:
        takes = f"its options: {', '.join(named)}" if named else "it takes none"
        raise EventDCError(f"{what}: unknown option{'s' if len(unknown) > 1 else ''} {', '.join(unknown)} "
                           f"({takes}){suffix}")
    for name, value in options.items():
        param = named[name]
        kinds = None if param.annotation is param.empty else _accepted_types(param.annotation)
        if kinds is not None and (not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds)):
            allowed = " or ".join(dict.fromkeys("a list" if k in (tuple, list) else k.__name__ for k in kinds))
            raise EventDCError(f"{what}: option {name} must be {allowed}, got {value!r}{suffix}")
