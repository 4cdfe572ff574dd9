"""Shipped weights: trained checkpoints inside the package, listed by ``weights/index.yaml``.

The weights folder is ``src/eventdc/weights/`` (package data), or the folder named by the
environment variable ``EVENTDC_WEIGHTS_DIR`` (tests, or a user's own set), or the ``weights_dir``
argument of every function here. It holds slim checkpoints (``eventdc.checkpoint.slim_checkpoint``:
no optimizer state) and ``index.yaml``::

    format: eventdc-weights-index
    version: 1
    weights:
      NAME:                      # lower case, digits, '.', '_' and '-'
        file: NAME.pt            # relative to the weights folder
        model: eventdc-tiny      # registry name (model_spec.name)
        overrides: {}            # model_spec.overrides
        params: 1036189
        size_bytes: 4212345
        sha256: 64 hex digits    # checked before every load
        demo: true               # run by `eventdc demo`
        notes: free text
        added: 2026-12-13
        trained: {command: ..., config_name: ..., data: ..., steps: ..., git: ..., time: ...}
        test_metrics: {command: ..., all: {rmse_mm: ...}, dynamic: {...}, static: {...}}

The shipped files together may hold at most ``MAX_TOTAL_BYTES`` (20 MB); ``add_pretrained``
refuses more and a test checks the real set. See docs/pretrained.md.
"""

from __future__ import annotations

import argparse
import difflib
import hashlib
import json
import os
import re
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

from torch import nn

from eventdc.errors import EventDCError

WEIGHTS_ENV = "EVENTDC_WEIGHTS_DIR"
INDEX_FILE = "index.yaml"
INDEX_FORMAT = "eventdc-weights-index"
INDEX_VERSION = 1
MAX_TOTAL_BYTES = 20_000_000  # 20 MB, decimal: the cap on what the package ships
REQUIRED_KEYS = ("file", "model", "sha256", "size_bytes")
_NAME = re.compile(r"^[a-z0-9][a-z0-9._-]*$")
PathLike = str | os.PathLike


def weights_folder(override: PathLike | None = None) -> Path:
    """``override``, else ``$EVENTDC_WEIGHTS_DIR``, else the package's own ``weights/`` folder."""
    if override is not None:
        return Path(override)
    if os.environ.get(WEIGHTS_ENV):
        return Path(os.environ[WEIGHTS_ENV])
    return Path(__file__).resolve().parent / "weights"


def index_path(folder: PathLike | None = None) -> Path:
    return weights_folder(folder) / INDEX_FILE


def read_index(folder: PathLike | None = None) -> dict[str, dict[str, Any]]:
    """The index's entries by name (empty when the folder has no index); a malformed index is refused."""
    from eventdc.io import read_yaml

    path = index_path(folder)
    if not path.is_file():
        return {}
    doc = read_yaml(path) or {}
    if not isinstance(doc, dict) or doc.get("format") != INDEX_FORMAT:
        raise EventDCError(f"not a weights index (no 'format: {INDEX_FORMAT}')", path)
    if doc.get("version") != INDEX_VERSION:
        raise EventDCError(f"weights index version {doc.get('version')!r}; this eventdc reads {INDEX_VERSION}", path)
    entries = doc.get("weights") or {}
    if not isinstance(entries, dict):
        raise EventDCError("'weights' must map names to entries", path)
    for name, entry in entries.items():
        missing = [k for k in REQUIRED_KEYS if not isinstance(entry, dict) or k not in entry]
        if missing:
            raise EventDCError(f"entry {name!r} lacks {', '.join(missing)}", path)
    return entries


def list_pretrained(weights_dir: PathLike | None = None) -> list[str]:
    """Names of the shipped weights, sorted."""
    return sorted(read_index(weights_dir))


def unknown_name_hint(name: str, folder: PathLike | None = None) -> str:
    """``did you mean ...; shipped: ...`` for error messages."""
    names = list_pretrained(folder)
    if not names:
        return f"no pretrained weights are shipped in {weights_folder(folder)}"
    close = difflib.get_close_matches(name, names, n=3, cutoff=0.5)
    return (f"did you mean {', '.join(close)}? " if close else "") + f"shipped: {', '.join(names)}"


def pretrained_entry(name: str, weights_dir: PathLike | None = None) -> dict[str, Any]:
    entries = read_index(weights_dir)
    if name not in entries:
        raise EventDCError(f"unknown pretrained weights {name!r} ({unknown_name_hint(name, weights_dir)})",
                           index_path(weights_dir))
    return entries[name]


def sha256_file(path: PathLike) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def pretrained_path(name: str, weights_dir: PathLike | None = None) -> Path:
    """The checkpoint file of ``name``, after checking that it exists and matches the index's size and sha256."""
    entry = pretrained_entry(name, weights_dir)
    path = weights_folder(weights_dir) / entry["file"]
    if not path.is_file():
        raise EventDCError(f"pretrained weights {name!r}: file missing (listed in {index_path(weights_dir)})", path)
    size = path.stat().st_size
    if size != int(entry["size_bytes"]):
        raise EventDCError(f"pretrained weights {name!r}: {size} bytes, the index says {entry['size_bytes']} "
                           "(truncated or replaced file)", path)
    digest = sha256_file(path)
    if digest != entry["sha256"]:
        raise EventDCError(f"pretrained weights {name!r}: sha256 {digest[:12]}... does not match the index's "
                           f"{str(entry['sha256'])[:12]}... (corrupt or replaced file)", path)
    return path


def resolve_checkpoint(ref: PathLike) -> Path:
    """The file behind a ``--checkpoint`` argument: an existing file wins, else a shipped pretrained name.

    A pretrained file's size and sha256 are checked against the weights index before it is returned.
    """
    path = Path(ref)
    if path.is_file():
        return path
    if path.exists():
        raise EventDCError("is not a checkpoint file (a folder?)", path)
    if str(ref) in list_pretrained():
        return pretrained_path(str(ref))
    raise EventDCError("neither a checkpoint file nor the name of shipped pretrained weights ("
                       + unknown_name_hint(str(ref)) + ")", path)


def load_pretrained(name: str, use_ema: bool = True, weights_dir: PathLike | None = None) -> nn.Module:
    """The shipped model ``name`` in eval mode (its EMA weights when it has them and ``use_ema``)."""
    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint

    return model_from_checkpoint(load_checkpoint(pretrained_path(name, weights_dir)), use_ema=use_ema)


def total_bytes(weights_dir: PathLike | None = None) -> int:
    """Bytes of every file in the weights folder (what the package ships)."""
    folder = weights_folder(weights_dir)
    return sum(p.stat().st_size for p in folder.iterdir() if p.is_file()) if folder.is_dir() else 0


# -- changing the set ------------------------------------------------------------------------
@contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """One writer of the index at a time (two ``pretrained add`` runs must not lose an entry)."""
    import fcntl

    folder.mkdir(parents=True, exist_ok=True)
    fd = os.open(folder, os.O_RDONLY)  # the folder itself is the lock: no lock file to ship
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)


def _write_index(folder: Path, entries: dict[str, dict]) -> None:
    from eventdc.io import write_yaml

    write_yaml(folder / INDEX_FILE, {"format": INDEX_FORMAT, "version": INDEX_VERSION,
                                     "weights": {k: entries[k] for k in sorted(entries)}})


def _test_metrics(path: PathLike, command: str | None) -> dict[str, Any]:
    """The all / dynamic / static regions of an ``eventdc eval --json`` (``eventdc metrics``) file."""
    try:
        results = json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise EventDCError(f"not a readable metrics JSON ({exc})", path) from None
    if not isinstance(results, dict) or "all" not in results or "rmse_mm" not in (results.get("all") or {}):
        raise EventDCError("not an `eventdc metrics` / `eventdc eval --json` file (no all.rmse_mm)", path)
    out: dict[str, Any] = {"command": command}
    out.update({r: results[r] for r in ("all", "dynamic", "static") if r in results})
    return out


def _plain(value: Any) -> Any:
    """``value`` with tuples as lists and unknown objects as text, so the index stays plain YAML."""
    return json.loads(json.dumps(value, default=str))


def add_pretrained(name: str, source: PathLike, *, notes: str = "", command: str | None = None,
                   metrics: PathLike | None = None, metrics_command: str | None = None, demo: bool = True,
                   replace: bool = False, weights_dir: PathLike | None = None) -> dict[str, Any]:
    """Slim ``source`` into the weights folder as ``NAME.pt`` and list it in the index; returns the entry.

    The file is written atomically, checked to rebuild its model, and only then entered in the
    index (itself rewritten atomically). Exceeding ``MAX_TOTAL_BYTES`` in all is refused.
    """
    from eventdc.checkpoint import load_checkpoint, model_from_checkpoint, slim_checkpoint

    if not _NAME.match(name):
        raise EventDCError(f"pretrained name {name!r}: use lower case letters, digits, '.', '_' and '-'")
    from eventdc.io import check_output

    folder = weights_folder(weights_dir)
    # Before any work: not onto its own source, and a folder that can be written.
    check_output(folder / f"{name}.pt", "the weights file", inputs={"--from": source, "--metrics": metrics},
                 protect=False)
    test_metrics = _test_metrics(metrics, metrics_command) if metrics else None
    with _locked(folder):
        entries = read_index(folder)
        if name in entries and not replace:
            raise EventDCError(f"pretrained weights {name!r} already exist (pass --replace to overwrite)",
                               index_path(folder))
        target = folder / f"{name}.pt"
        staging = folder / f".{name}.pt.adding"
        try:
            state = slim_checkpoint(source, staging)
            model = model_from_checkpoint(load_checkpoint(staging))  # refuse what would not load later
            size = staging.stat().st_size
            old = target.stat().st_size if target.is_file() else 0
            total = total_bytes(folder) - old  # the staging file counts already; it replaces the old one
            if total > MAX_TOTAL_BYTES:
                raise EventDCError(f"adding {name!r} ({size / 1e6:.2f} MB) makes the shipped weights "
                                   f"{total / 1e6:.2f} MB, over the {MAX_TOTAL_BYTES / 1e6:.0f} MB cap", source)
            cfg, spec = state["config"], state["model_spec"]
            entry = {
                "file": target.name, "model": spec["name"], "overrides": dict(spec.get("overrides") or {}),
                "params": int(sum(p.numel() for p in model.parameters())), "size_bytes": int(size),
                "sha256": sha256_file(staging), "demo": bool(demo), "notes": notes,
                "added": time.strftime("%Y-%m-%d", time.gmtime()),
                "trained": {"command": command, "source": str(source), "config_name": cfg.get("name"),
                            "data": {k: cfg.get("data", {}).get(k) for k in ("dataset", "root", "representation")},
                            "steps": state.get("step"), "ema": state.get("ema") is not None,
                            "git": state.get("git"), "time": state.get("time")},
            }
            if test_metrics:
                entry["test_metrics"] = test_metrics
            entry = _plain(entry)
            os.replace(staging, target)
        finally:
            staging.unlink(missing_ok=True)
        entries[name] = entry
        _write_index(folder, entries)
    return entry


def remove_pretrained(name: str, weights_dir: PathLike | None = None) -> None:
    """Drop ``name`` from the index, then its file."""
    folder = weights_folder(weights_dir)
    with _locked(folder):
        entries = read_index(folder)
        entry = pretrained_entry(name, folder)
        del entries[name]
        _write_index(folder, entries)
        if not any(e["file"] == entry["file"] for e in entries.values()):
            (folder / entry["file"]).unlink(missing_ok=True)


# -- command ----------------------------------------------------------------------------------
def format_table(entries: dict[str, dict]) -> str:
    lines = ["| name | model | params (M) | size (MB) | demo | test RMSE (mm) | dynamic RMSE (mm) |",
             "|---|---|---|---|---|---|---|"]
    for name in sorted(entries):
        e = entries[name]
        m = e.get("test_metrics") or {}
        rmse = lambda region: f"{m[region]['rmse_mm']:.1f}" if region in m else "-"
        params = f"{e['params'] / 1e6:.2f}" if "params" in e else "-"
        lines.append(f"| {name} | {e['model']} | {params} | {int(e['size_bytes']) / 1e6:.2f} | "
                     f"{'yes' if e.get('demo', True) else 'no'} | {rmse('all')} | {rmse('dynamic')} |")
    return "\n".join(lines)


def _cmd_list(args) -> int:
    entries = read_index(args.weights_dir)
    folder = weights_folder(args.weights_dir)
    if not entries:
        print(f"no pretrained weights in {folder} (add some with `eventdc pretrained add`)")
        return 0
    print(format_table(entries))
    print(f"{len(entries)} in {folder}, {total_bytes(folder) / 1e6:.2f} MB of {MAX_TOTAL_BYTES / 1e6:.0f} MB")
    return 0


def _cmd_add(args) -> int:
    entry = add_pretrained(args.name, args.source, notes=args.notes, command=args.command, metrics=args.metrics,
                           metrics_command=args.metrics_command, demo=not args.no_demo, replace=args.replace,
                           weights_dir=args.weights_dir)
    print(f"added {args.name}: {entry['model']}, {entry['params'] / 1e6:.2f} M params, "
          f"{entry['size_bytes'] / 1e6:.2f} MB, sha256 {entry['sha256'][:12]}... in {weights_folder(args.weights_dir)}")
    return 0


def _cmd_remove(args) -> int:
    from eventdc.io import check_output

    check_output(index_path(weights_folder(args.weights_dir)), "--weights-dir", protect=False)
    remove_pretrained(args.name, args.weights_dir)
    print(f"removed {args.name} from {weights_folder(args.weights_dir)}")
    return 0


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("pretrained")
    sub = p.add_subparsers(dest="pretrained_command", required=True, metavar="SUBCOMMAND")
    folder_help = f"weights folder (default: ${WEIGHTS_ENV}, else the package's weights/)"
    ls = sub.add_parser("list", help="name, model, params, size and test RMSE of each")
    ls.add_argument("--weights-dir", help=folder_help)
    ls.set_defaults(func=_cmd_list)
    add = sub.add_parser("add", help="slim a trained checkpoint into the shipped set",
                         formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    add.add_argument("name", help="name to load it by (lower case, digits, . _ -)")
    add.add_argument("--from", dest="source", required=True, metavar="CKPT", help="checkpoint from `eventdc train`")
    add.add_argument("--notes", default="", help="free text for the index")
    add.add_argument("--command", help="the command that trained it (recorded in the index)")
    add.add_argument("--metrics", metavar="JSON", help="its test metrics (`eventdc eval --json` output)")
    add.add_argument("--metrics-command", help="the command that wrote --metrics")
    add.add_argument("--no-demo", action="store_true", help="do not run it in `eventdc demo`")
    add.add_argument("--replace", action="store_true", help="overwrite an entry of the same name")
    add.add_argument("--weights-dir", help=folder_help)
    add.set_defaults(func=_cmd_add)
    rm = sub.add_parser("remove", help="drop an entry and its file")
    rm.add_argument("name", help="the entry to drop (`eventdc pretrained list`)")
    rm.add_argument("--weights-dir", help=folder_help)
    rm.set_defaults(func=_cmd_remove)
