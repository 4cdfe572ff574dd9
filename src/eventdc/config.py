"""Run configuration: YAML files with ``base:`` inheritance, ``key=value`` overrides, strict keys.

A config is a nested dict. ``DEFAULTS`` lists every key the trainer reads; a file or override naming a
key that is not there is refused, so a typo never silently falls back to a default. ``SCHEMA`` gives
each key's type and range: a value outside it (``train.batch_size=0``, ``optim.lr=.nan``) is refused
by name when the config is read, and the resolved config holds values of those types. Sections whose
content belongs to another component (``model.overrides``, ``loss``, ``data.representation``) are
passed through and checked by that component (``build_model``, ``build_loss``, ``make_representation``).

A file may start with ``base: other.yaml`` (or a list of files), resolved relative to itself; the
bases are merged in order, then the file on top.
"""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any, Callable

import yaml

from eventdc.checks import check_number
from eventdc.errors import EventDCError
from eventdc.io import read_yaml

# Sections whose keys are owned (and validated) by another component.
FREE_FORM = ("model.overrides", "loss", "data.representation", "data.options")

DEFAULTS: dict[str, Any] = {
    "name": "run",
    "seed": 0,
    "out_dir": "runs/run",
    "device": "auto",  # auto | cpu | cuda | cuda:N
    "threads": 0,  # torch and numba (event representation) threads; 0 = their defaults
    "imports": [],  # modules to import first, e.g. your own package that registers models/datasets
    "deterministic": True,  # torch.use_deterministic_algorithms (warn-only on ops that lack one)
    "dcn_backend": None,  # deformable-conv kernel for the run: null = eventdc.ops' default (numba), or torch | numba
    "model": {"name": "eventdc-tiny", "overrides": {}},
    "loss": {"w_re": 1.0, "w_str": 1.0, "w_mot": 0.1},
    "data": {
        "dataset": "eventdc",  # a registered dataset: eventdc, eventdc-released, kitti-dc, dsec, mvsec
        "root": "data/fullsyn-cpu",
        "options": {},  # extra keyword arguments of that dataset's constructor
        "train_split": "train",
        "val_split": "val",
        "representation": {"name": "voxel", "num_bins": 5},  # for datasets that take one
        "crop": None,  # [height, width] random training crop; null = full frames
        "hflip": True,
        "color_jitter": 0.2,  # brightness, contrast and saturation jitter amplitude
        "num_workers": 0,
    },
    "optim": {"lr": 1.0e-3, "weight_decay": 0.01, "betas": [0.9, 0.999], "eps": 1.0e-8, "grad_clip": 1.0},
    # The paper's OneCycle: warm up linearly from initial_lr to optim.lr over warmup_fraction of the
    # steps, then cosine decay to final_lr.
    "schedule": {"warmup_fraction": 0.1, "initial_lr": 2.0e-5, "final_lr": 2.0e-4},
    "train": {
        "steps": 1000,
        "batch_size": 2,  # global: split evenly over the DDP processes, so results do not change with N
        "amp": False,  # bfloat16 autocast on CPU, float16 with a GradScaler on CUDA
        "ema_decay": 0.0,  # 0 = no EMA weights; e.g. 0.999
        "sync_bn": True,  # SyncBatchNorm under DDP on CUDA (PyTorch has no CPU SyncBatchNorm)
        "find_unused_parameters": False,  # DDP: needed when an ablation leaves parameters without gradient
        "log_every": 10,
        "ckpt_every": 200,
        "val_every": 500,
        "image_every": 500,
    },
    # Validation: ``metric`` of ``region`` (all, lidar_fov, dynamic, ...) picks best.pt.
    "val": {"max_samples": 0, "batch_size": 1, "metric": "rmse_mm", "region": "all", "min_depth": None,
            "max_depth": None},
}


Check = Callable[[str, Any], Any]  # (dotted key, value) -> the value as its type, or ValueError


def _num(kind: type, low: float | None = None, high: float | None = None, **bounds) -> Check:
    return lambda key, value: check_number(value, key, kind, low, high, **bounds)


def _typed(kind: type, what: str) -> Check:
    def check(key: str, value: Any) -> Any:
        if not isinstance(value, kind):
            raise ValueError(f"{key} must be {what}, got {value!r}")
        return value
    return check


def _optional(check: Check) -> Check:
    return lambda key, value: None if value is None else check(key, value)


def _pair(check: Check) -> Check:
    def pair(key: str, value: Any) -> list:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ValueError(f"{key} must be a list of two values, got {value!r}")
        return [check(f"{key}[{i}]", v) for i, v in enumerate(value)]
    return pair


def _str_list(key: str, value: Any) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{key} must be a list of names, got {value!r}")
    return value


_str, _bool = _typed(str, "a string"), _typed(bool, "true or false")
_positive, _nonneg, _count, _every = _num(float, 0, low_open=True), _num(float, 0), _num(int, 0), _num(int, 1)

# The type and range of every key of DEFAULTS outside FREE_FORM (a test checks that none is missing).
SCHEMA: dict[str, Check] = {
    "name": _str, "seed": _count, "out_dir": _str, "device": _str, "threads": _count, "imports": _str_list,
    "deterministic": _bool, "dcn_backend": _optional(_str),
    "model.name": _str,
    "data.dataset": _str, "data.root": _str, "data.train_split": _str, "data.val_split": _str,
    "data.crop": _optional(_pair(_every)), "data.hflip": _bool, "data.color_jitter": _nonneg,
    "data.num_workers": _count,
    "optim.lr": _positive, "optim.weight_decay": _nonneg, "optim.betas": _pair(_num(float, 0, 1, high_open=True)),
    "optim.eps": _positive, "optim.grad_clip": _nonneg,  # grad_clip 0: no clipping
    "schedule.warmup_fraction": _num(float, 0, 1), "schedule.initial_lr": _nonneg, "schedule.final_lr": _nonneg,
    "train.steps": _every, "train.batch_size": _every, "train.amp": _bool,
    "train.ema_decay": _num(float, 0, 1, high_open=True), "train.sync_bn": _bool,
    "train.find_unused_parameters": _bool, "train.log_every": _every, "train.ckpt_every": _every,
    "train.val_every": _every, "train.image_every": _every,
    "val.max_samples": _count, "val.batch_size": _every, "val.metric": _str, "val.region": _str,
    "val.min_depth": _optional(_nonneg), "val.max_depth": _optional(_positive),
}


def _merge(base: dict, top: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in top.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def _read_with_bases(path: Path, chain: tuple[Path, ...] = ()) -> dict:
    path = path.resolve()
    if path in chain:
        raise EventDCError(f"'base' cycle: {' -> '.join(str(p) for p in chain + (path,))}", path)
    data = read_yaml(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise EventDCError(f"a config must be a mapping, got {type(data).__name__}", path)
    bases = data.pop("base", None) or []
    merged: dict = {}
    for base in [bases] if isinstance(bases, str) else bases:
        merged = _merge(merged, _read_with_bases(path.parent / base, chain + (path,)))
    return _merge(merged, data)


def parse_override(text: str) -> tuple[list[str], Any]:
    """``"optim.lr=3e-4"`` -> (["optim", "lr"], 0.0003). The value is parsed as YAML."""
    key, sep, raw = text.partition("=")
    if not sep or not key.strip():
        raise EventDCError(f"override {text!r} is not key=value (e.g. optim.lr=3e-4)")
    try:
        value = yaml.safe_load(raw) if raw.strip() else None
    except yaml.YAMLError:
        raise EventDCError(f"override {text!r}: value is not valid YAML") from None
    # YAML 1.1 reads "3e-4" as a string; numbers written that way are meant as floats.
    if isinstance(value, str):
        try:
            value = float(value)
        except ValueError:
            pass
    return key.strip().split("."), value


def _set(config: dict, keys: list[str], value: Any) -> None:
    node = config
    for k in keys[:-1]:
        child = node.get(k)
        if not isinstance(child, dict):
            child = node[k] = {}
        node = child
    node[keys[-1]] = value


def validate(config: dict, source: str | os.PathLike | None = None) -> None:
    """Refuse keys that ``DEFAULTS`` does not know (naming the key and listing the known ones) and
    values outside ``SCHEMA``; values are converted to their key's type in place (e.g. 1 -> 1.0)."""
    def walk(node: dict, defaults: dict, prefix: str) -> None:
        for key, value in node.items():
            dotted = f"{prefix}{key}"
            if key not in defaults:
                known = ", ".join(f"{prefix}{k}" for k in defaults)
                raise EventDCError(f"unknown config key {dotted!r} (known here: {known})", source)
            if dotted in FREE_FORM:
                if value is not None and not isinstance(value, dict):
                    raise EventDCError(f"config key {dotted!r} must be a mapping, got {value!r}", source)
                continue
            if isinstance(defaults[key], dict):
                if not isinstance(value, dict):
                    raise EventDCError(f"config key {dotted!r} must be a mapping, got {value!r}", source)
                walk(value, defaults[key], dotted + ".")
            elif dotted in SCHEMA:
                try:
                    node[key] = SCHEMA[dotted](dotted, value)
                except ValueError as exc:
                    raise EventDCError(str(exc), source) from None
    walk(config, DEFAULTS, "")


def apply_overrides(config: dict, overrides: list[str] = ()) -> dict:
    """Set each ``key=value`` in ``config`` (in place), refusing unknown keys; returns ``config``."""
    for text in overrides:
        keys, value = parse_override(text)
        probe: dict = {}
        _set(probe, keys, value)
        validate(probe, f"override {text}")
        _set(config, keys, value)
    return config


def load_config(path: str | os.PathLike | None, overrides: list[str] = ()) -> dict:
    """The resolved config: ``DEFAULTS`` <- file (with its bases) <- ``key=value`` overrides."""
    user: dict = {}
    if path is not None:
        user = _read_with_bases(Path(path))
        validate(user, path)
    apply_overrides(user, overrides)
    config = _merge(DEFAULTS, user)
    for section in FREE_FORM:  # a file's mapping replaces the default one, it is not merged into it
        keys = section.split(".")
        node_user, node_cfg = user, config
        for k in keys[:-1]:
            node_user, node_cfg = node_user.get(k, {}), node_cfg[k]
        if keys[-1] in node_user:
            node_cfg[keys[-1]] = copy.deepcopy(node_user[keys[-1]] or {})
    validate(config, path)  # the defaults' types too (an int where a float is meant becomes a float)
    return config
