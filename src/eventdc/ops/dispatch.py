"""What the ops' fast paths share: whether a call is being traced, and their optional numba modules."""

from __future__ import annotations

from contextlib import contextmanager
from types import ModuleType

import torch

_modules: dict[str, ModuleType | None] = {}


def tracing() -> bool:
    """True while exporting to ONNX, tracing with TorchScript or compiling: then only pure-PyTorch paths run."""
    return torch.onnx.is_in_onnx_export() or torch.jit.is_tracing() or torch.compiler.is_compiling()


def numba_module(name: str) -> ModuleType | None:
    """``eventdc.ops.<name>``, a module of numba kernels, imported on first use (numba loads in ~1 s), or
    None where numba cannot be imported (then the callers run their pure-PyTorch paths)."""
    if name not in _modules:
        try:
            _modules[name] = _import(name)
        except ImportError:
            _modules[name] = None
    return _modules[name]


@contextmanager
def without_numba(name: str):
    """Within this block ``numba_module(name)`` is None, as where numba cannot be imported: the callers
    take their pure-PyTorch paths (for benchmarks and for tests of the fallbacks)."""
    missing = object()
    saved = _modules.get(name, missing)
    _modules[name] = None
    try:
        yield
    finally:
        if saved is missing:
            del _modules[name]
        else:
            _modules[name] = saved


def _import(name: str) -> ModuleType:
    # Spelled out, not importlib: tests/test_layering.py reads the import graph from these statements.
    if name == "deform_conv_numba":
        from eventdc.ops import deform_conv_numba as module
    elif name == "propagation_numba":
        from eventdc.ops import propagation_numba as module
    else:
        raise KeyError(f"no numba module {name!r} in eventdc.ops")
    return module
