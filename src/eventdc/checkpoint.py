"""Checkpoints: atomic save, checked load, and rebuilding the model they were trained with.

A checkpoint is a ``torch.save`` dict with ``format == "eventdc-checkpoint"``. It holds the resolved
config, the package version and git hash, the model spec (``model.eventdc_spec``: registry name,
overrides and, for EventDC, every resolved option) and its weights, optionally EMA weights, and (for ``last.pt``) everything ``--resume``
needs: optimizer, scheduler, scaler, step and RNG states. Loading uses ``weights_only=True``, so a
checkpoint cannot run code.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import torch
from torch import nn

from eventdc.errors import EventDCError
from eventdc.io import atomic_path

FORMAT = "eventdc-checkpoint"


def git_hash() -> str | None:
    """``HEAD`` of the source tree this package runs from (``+dirty`` with local changes), if any."""
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True,
                              timeout=10)
        if head.returncode != 0:
            return None
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return head.stdout.strip() + ("+dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return None


def save_checkpoint(path: str | os.PathLike, state: dict[str, Any]) -> None:
    """Write ``state`` atomically: a kill mid-write leaves the previous file intact."""
    with atomic_path(path) as tmp:
        torch.save({"format": FORMAT, **state}, tmp)


def load_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Read a checkpoint; anything that is not a complete eventdc checkpoint is refused by name."""
    path = Path(path)
    if not path.is_file():
        raise EventDCError("checkpoint not found", path)
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for truncated or foreign files
        first = (str(exc).splitlines() or [type(exc).__name__])[0][:120]  # some have no message
        what = "an empty file" if path.stat().st_size == 0 else f"truncated or not a torch file: {first}"
        raise EventDCError(f"not a readable checkpoint ({what})", path) from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise EventDCError("not an eventdc checkpoint (no 'format: eventdc-checkpoint' entry)", path)
    for key in ("model_spec", "model", "config"):
        if key not in state:
            raise EventDCError(f"checkpoint lacks {key!r}", path)
    state["path"] = str(path)
    return state


def load_weights(model: nn.Module, weights: dict, source: str | os.PathLike | None = None) -> None:
    """``load_state_dict`` that reports a mismatch in one line (another model's checkpoint)."""
    own = model.state_dict()
    missing = [k for k in own if k not in weights]
    unexpected = [k for k in weights if k not in own]
    shapes = [k for k in own if k in weights and tuple(own[k].shape) != tuple(weights[k].shape)]
    if missing or unexpected or shapes:
        parts = []
        if missing:
            parts.append(f"{len(missing)} missing (e.g. {missing[0]!r})")
        if unexpected:
            parts.append(f"{len(unexpected)} unexpected (e.g. {unexpected[0]!r})")
        if shapes:
            k = shapes[0]
            parts.append(f"{len(shapes)} of another shape (e.g. {k!r}: {tuple(weights[k].shape)} "
                         f"vs {tuple(own[k].shape)})")
        raise EventDCError("weights do not fit this model (a checkpoint of another model?): "
                           + "; ".join(parts), source)
    model.load_state_dict(weights)


def model_from_checkpoint(state: dict[str, Any], use_ema: bool = True,
                          expect_model: str | None = None) -> nn.Module:
    """The checkpoint's model with its weights (the EMA weights when present and ``use_ema``), in eval mode."""
    from eventdc.models import build_model
    from eventdc.models.registry import option_defaults

    spec = state["model_spec"]
    source = state.get("path")
    if expect_model is not None and spec["name"] != expect_model:
        raise EventDCError(f"checkpoint is of model {spec['name']!r}, not {expect_model!r}", source)
    from eventdc.models.eventdc import legacy_overrides

    import_modules(state["config"].get("imports", []))
    weights = state["ema"] if use_ema and state.get("ema") is not None else state["model"]
    if "resolved" in spec:  # every option as trained, whatever the preset says today
        # An option added since the checkpoint was written takes its default (it did not exist then),
        # not today's preset value (eventdc-tiny's deskew came after its motion fill).
        resolved = {**{k: v for k, v in option_defaults(spec["name"]).items() if k not in spec["resolved"]},
                    **spec["resolved"]}
        model = build_model(spec["name"], **resolved)
        model.eventdc_spec = dict(spec)  # as recorded: the overrides the user gave, not every option
    else:  # checkpoints from before the resolved options were recorded
        overrides = dict(spec.get("overrides", {}))
        model = build_model(spec["name"], **overrides)
        legacy = legacy_overrides(model, overrides, weights)
        if legacy:
            model = build_model(spec["name"], **overrides, **legacy)
    load_weights(model, weights, source)
    return model.eval()


def import_modules(names: list[str]) -> None:
    """Import user modules named in a config (``imports:``) so that their models register."""
    import importlib

    for name in names or []:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            raise EventDCError(f"config 'imports': cannot import {name!r} ({exc})") from None


# Entries only ``--resume`` needs; a shipped (slim) checkpoint leaves them out.
TRAINING_STATE_KEYS = ("optimizer", "scheduler", "scaler", "rng")


def slim_state(state: dict[str, Any]) -> dict[str, Any]:
    """``state`` without its training state: the weights (raw and EMA), config, spec and metadata."""
    compact = lambda sd: None if sd is None else {k: v.detach().cpu().contiguous().clone() for k, v in sd.items()}
    out = {k: v for k, v in state.items() if k not in TRAINING_STATE_KEYS and k not in ("path", "format")}
    out["model"], out["ema"] = compact(state["model"]), compact(state.get("ema"))
    return out


def slim_checkpoint(src: str | os.PathLike, dst: str | os.PathLike) -> dict[str, Any]:
    """Write ``src`` without its optimizer, scheduler, scaler and RNG states to ``dst`` (atomically).

    What ``model_from_checkpoint`` needs (spec, weights, EMA weights, config) and the metadata stay, so
    ``eventdc eval`` / ``infer`` / ``export`` read the result like the original; ``--resume`` does not.
    Returns the slim state (as ``load_checkpoint(dst)`` would, without ``path``).
    """
    state = slim_state(load_checkpoint(src))
    save_checkpoint(dst, state)
    return state

