"""Kernels: deformable convolution (numba CPU kernels by default, pure PyTorch wherever they do not apply,
torchvision's kernel selectable); the selective (state-space) scan of Mamba in pure PyTorch."""
from eventdc.ops.deform_conv import (BACKENDS, DEFAULT_BACKEND, DeformConv2d, deform_conv2d, get_default_backend,
                                     set_default_backend)
from eventdc.ops.selective_scan import selective_scan

__all__ = ["BACKENDS", "DEFAULT_BACKEND", "DeformConv2d", "deform_conv2d", "get_default_backend", "selective_scan", "set_default_backend"]
