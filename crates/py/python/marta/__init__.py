"""Marta from Python: rendering, the attention pipeline on numpy arrays, and readers
of the runs the ``marta`` command line (or these functions) made.

The heavy work is Rust (``marta._core``); this package only wires it.
"""

import functools

from ._core import Attention, render, version
from ._core import attention as _attention
from .run import Run, load_run


@functools.wraps(_attention)
def attention(*args, **kwargs):
    return _attention(*args, **kwargs)


# `marta.attention(rgb, depth)` is one step; `marta.attention.Attention(config)` keeps
# its state over steps.
attention.Attention = Attention

__all__ = ["Attention", "Run", "attention", "load_run", "render", "version"]
