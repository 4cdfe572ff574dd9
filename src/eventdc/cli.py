"""eventdc: event-camera-guided depth completion, from event files to trained, evaluated models.

Every failure on bad input is one line, "error: FILE: problem", and exit status 2.
"eventdc COMMAND --help" explains a command.
"""

from __future__ import annotations

import argparse
import importlib
import re
import sys
from typing import Iterable

from eventdc.version import __version__
from eventdc.errors import EventDCError

# Each command: the module whose ``add_parser(subparsers)`` registers it, and its one-line help.
# A module is imported only when its command runs, so ``eventdc --help`` needs neither torch, numba
# nor OpenCV (it starts in well under a second; benchmarks/cli_startup.py measures it).
COMMANDS: dict[str, tuple[str, str]] = {
    "metrics": ("eventdc.metrics", "score prediction PNGs against GT PNGs (KITTI convention)"),
    "build": ("eventdc.datasets.builders", "build an eventdc-layout dataset from a recording"),
    "events": ("eventdc.events.cli", "event files: info, convert, render, simulate"),
    "demo": ("eventdc.demo", "shipped models and baselines on a fresh dynamic scene: metrics table, "
                             "metrics.json, panel.png"),
    "pretrained": ("eventdc.pretrained", "the shipped trained weights: list, add, remove"),
    "train": ("eventdc.train", "train a model from a config (torchrun for DDP)"),
    "eval": ("eventdc.evaluate", "metrics (all / dynamic / static / lidar_fov) of a checkpoint or a method"),
    "infer": ("eventdc.infer", "dense depth from a checkpoint, at any resolution"),
    "export": ("eventdc.export", "export a checkpoint to ONNX, with a parity check"),
    "bench": ("eventdc.bench", "parameters, MACs, latency and memory of models"),
    "synth": ("eventdc.synth.cli", "the dynamic-scene data engine: generate a dataset"),
    "synth-merge": ("eventdc.synth.cli", "merge shard folders of 'eventdc synth' into one dataset"),
    "synth-presets": ("eventdc.synth.cli", "list the data engine's presets and config keys"),
}

# A free ``key=value`` argument (config override); such arguments may come anywhere after the command.
_OVERRIDE = re.compile(r"^[A-Za-z_][\w.-]*=")


class Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, like every other eventdc error."""

    def error(self, message: str):
        self.exit(2, f"error: {message} (see '{self.prog} --help')\n")


class _Only:
    """Stands in for the subparsers action while one command's module registers its parsers: only
    the command being built gets through (a module may register several), with the table's help."""

    def __init__(self, action, name: str):
        self.action, self.name = action, name

    def add_parser(self, name: str, **kwargs) -> argparse.ArgumentParser:
        if name != self.name:
            return Parser(add_help=False)  # a sibling command of the same module, not needed now
        help_text = COMMANDS[name][1]
        kwargs.setdefault("description", help_text[0].upper() + help_text[1:] + ".")
        return self.action.add_parser(name, help=help_text, **kwargs)


def build_parser(commands: Iterable[str] = ()) -> argparse.ArgumentParser:
    """The ``eventdc`` parser, with the full parsers of ``commands`` and a one-line entry for the others."""
    parser = Parser(prog="eventdc", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"eventdc {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    wanted = set(commands)
    for name, (module, help_text) in COMMANDS.items():
        if name in wanted:
            importlib.import_module(module).add_parser(_Only(sub, name))
        else:
            sub.add_parser(name, help=help_text, add_help=False)
    return parser


def _command_in(argv: list[str]) -> str | None:
    """The command named in ``argv`` (its first argument that is not an option), if it is one."""
    first = next((a for a in argv if not a.startswith("-")), None)
    return first if first in COMMANDS else None


def parse_args(argv: list[str]) -> argparse.Namespace:
    """Parse ``argv``; ``key=value`` overrides may come anywhere after the command."""
    command = _command_in(argv)
    parser = build_parser([command] if command else [])
    args, extra = parser.parse_known_args(argv)
    if extra and isinstance(getattr(args, "overrides", None), list):
        args.overrides += [a for a in extra if _OVERRIDE.match(a)]
        extra = [a for a in extra if not _OVERRIDE.match(a)]
    if extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def main(argv: list[str] | None = None) -> int:
    """Run one ``eventdc`` command; returns the exit status (2 for bad input, with one line on stderr)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error already printed in one line
        return exc.code if isinstance(exc.code, int) else 0 if exc.code is None else 2
    try:
        return int(args.func(args) or 0)
    except EventDCError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # an output that cannot be written, a disk that fills up, ...
        where = exc.filename or "output"
        print(f"error: {where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
