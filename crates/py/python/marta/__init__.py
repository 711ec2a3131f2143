"""Marta from Python: rendering, the attention pipeline on numpy arrays, and readers
of the runs the ``marta`` command line (or these functions) made.

The heavy work is Rust (``marta._core``); this package only wires it.
"""

import functools

from . import _core
from ._core import Attention, render, version
from ._core import attention as _attention
from .env import Agent, Env, register as _register
from .run import Run, load_run, load_study

_register()


def train(config, out, **options) -> Run:
    """Trains one stage into folder ``out``, as ``marta train`` does, and returns the
    run. Options: ``episodes``, ``seed``, ``transport`` (``"inproc"``, the default,
    ``"threads"`` or ``"processes"``), ``set`` (a list of ``"key=value"`` overrides),
    ``start_from`` (a memory file), ``resume`` and ``force``.

    A progress bar shows on a terminal. Ctrl-C stops the run on a whole episode and
    raises KeyboardInterrupt; ``resume=True`` continues it. Bad input is a
    ValueError (a missing file a FileNotFoundError), naming the file and key.
    """
    _core.train(config, out, **options)
    return load_run(out)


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
    "attention",
    "load_run",
    "load_study",
    "render",
    "train",
    "version",
]
