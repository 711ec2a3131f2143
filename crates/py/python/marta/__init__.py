"""Marta from Python: rendering, the attention pipeline on numpy arrays, and readers
of the runs the ``marta`` command line (or these functions) made.

The heavy work is Rust (``marta._core``); this package only wires it.
"""

import functools
import sys

from . import _core
from ._core import Attention, render, version
from ._core import attention as _attention
from .env import Agent, Env, VectorEnv, register as _register
from .entry import Study, claims, curriculum, study, train, validate
from .run import Run, load_run, load_study

__version__: str = version()

_register()
# Child runs and actors started from Python run `python -m marta`, the same program.
_core.set_marta_command(sys.executable, ["-m", "marta"])


@functools.wraps(_attention)
def attention(*args, **kwargs):
    return _attention(*args, **kwargs)


# `marta.attention(rgb, depth)` is one step; `marta.attention.Attention(config)` keeps
# its state over steps.
attention.Attention = Attention

__all__ = [
    "Agent",
    "Attention",
    "Env",
    "Run",
    "Study",
    "VectorEnv",
    "claims",
    "curriculum",
    "attention",
    "load_run",
    "load_study",
    "render",
    "study",
    "train",
    "validate",
    "version",
    "__version__",
]
