"""Marta from Python: rendering, the attention pipeline on numpy arrays, and readers
of the runs the ``marta`` command line (or these functions) made.

The heavy work is Rust (``marta._core``); this package only wires it.
"""

from ._core import attention, render, version
from .run import Run, load_run

__all__ = ["Run", "attention", "load_run", "render", "version"]
