"""Kernels: deformable convolution in pure PyTorch by default; optional numba backend, torchvision's kernel selectable."""
from eventdc.ops.deform_conv import (BACKENDS, DeformConv2d, deform_conv2d, get_default_backend,
                                     set_default_backend)

__all__ = ["BACKENDS", "DeformConv2d", "deform_conv2d", "get_default_backend", "set_default_backend"]
