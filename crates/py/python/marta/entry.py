"""The entry points: ``train``, ``curriculum``, ``validate``, ``claims`` and ``study``
call the same library code as the ``marta`` command line. Each shows a progress bar
on a terminal (none in a pipe or a notebook log), and Ctrl-C stops it into a run that
``resume=True`` continues, raising KeyboardInterrupt. Bad input is a ValueError (a
missing file a FileNotFoundError), naming the file and key.
"""

from __future__ import annotations

from os import PathLike
from pathlib import Path

from . import _core
from .run import Run, load_run, load_study

Pathish = str | PathLike


def _path(p, what: str) -> str:
    if not isinstance(p, (str, PathLike)):
        raise TypeError(f"{what} must be a path, not {type(p).__name__}")
    return str(p)


def train(config: Pathish, out: Pathish, **options) -> Run:
    """Trains one stage into folder ``out``, as ``marta train`` does, and returns the
    run. Options: ``episodes``, ``seed``, ``transport`` (``"inproc"``, the default,
    ``"threads"`` or ``"processes"``), ``set`` (the overrides of ``--set``: a dict of
    dotted keys and values, or a list of ``"key=value"``), ``profile`` (a built-in name
    such as ``"authors-mechanics"`` or a profile file), ``learner`` (``"table"`` or
    ``"network"``), ``start_from`` (a memory file), ``resume`` and ``force``. A bad key
    raises ValueError naming it."""
    _core.train(_path(config, "config"), _path(out, "out"), **options)
    return load_run(out)


def curriculum(config: Pathish = "configs/curriculum.toml", out: Pathish | None = None,
               **options) -> Run:
    """Runs the curriculum (stage 1, then stages 2 and 3 with reuse and from scratch),
    as ``marta curriculum`` does, and returns the run. Options: ``episodes``, ``seed``,
    ``seeds`` (several in parallel, into ``seed-<k>/``), ``batch`` (train the seeds'
    runs in this process, that many worlds stepped together), ``transport``, ``set``,
    ``profile`` and ``learner`` (as for ``train``), ``resume`` and ``force``. The folder
    gets the figures and ``claims.md``."""
    out = _core.curriculum(_path(config, "config"), None if out is None else _path(out, "out"),
                           **options)
    return load_run(out) if (Path(out) / "stage1").is_dir() else Run(Path(out), {})


def validate(source: Pathish, **options):
    """Runs the validation experiments on a run folder or memory file, as ``marta
    validate`` does; writes ``validation.md`` and ``validation.csv`` and returns the
    verdicts as a pandas DataFrame. Options: ``experiment`` (``"1A"`` … or ``"all"``),
    ``scenarios`` (the folder, ``configs/validate`` by default), ``episodes``,
    ``force``."""
    import pandas as pd

    if "scenarios" in options:
        options["scenarios"] = _path(options["scenarios"], "scenarios")
    table = Path(_core.validate(_path(source, "source"), **options))
    return pd.read_csv(table.with_suffix(".csv"), keep_default_na=False)


def claims(*runs: Pathish):
    """The paper's claims measured on curriculum folders (one per seed, or a folder of
    ``seed-*`` runs), as ``marta claims`` does: a pandas DataFrame, one row per claim,
    with the two means compared, the mean difference and its 95% bootstrap interval, how
    many seeds agree, the verdict and whether it holds."""
    import pandas as pd

    if not runs:
        raise ValueError("claims needs at least one curriculum folder")
    return pd.DataFrame(_core.claims([_path(r, "run") for r in runs]))


class Study:
    """A study folder: ``.table`` (the table of ``study.md``, a DataFrame), ``.page``
    (``study.md``'s text) and ``.run(variant, seed)`` (one curriculum, a ``Run``)."""

    def __init__(self, path: Path):
        self.path = path

    def __repr__(self) -> str:
        return f"Study({str(self.path)!r})"

    @property
    def table(self):
        return load_study(self.path)

    @property
    def page(self) -> str:
        return (self.path / "study.md").read_text()

    def run(self, variant: str, seed: int) -> Run:
        return load_run(self.path / variant / f"seed-{seed}")


def study(config: Pathish = "configs/study.toml", out: Pathish | None = None, *,
          backend: str = "local", address: str | None = None, **options) -> Study:
    """Runs a study (the curriculum over seeds × variants), validates it and writes
    ``study.md``, as ``marta study`` does. ``backend="local"`` runs the curricula as
    parallel processes here; ``backend="ray"`` runs them as Ray tasks, one curriculum
    arm per task, and gathers every task's folder into the study folder (``address``:
    None starts a local Ray, ``"auto"`` or a URL joins a cluster). Options: ``seeds``,
    ``episodes``, ``scenarios``, ``resume``, ``force`` and, locally, ``batch`` (train
    the curricula in this process, that many worlds stepped together)."""
    config = _path(config, "config")
    out = None if out is None else _path(out, "out")
    if "scenarios" in options:
        options["scenarios"] = _path(options["scenarios"], "scenarios")
    if backend == "local":
        if address is not None:
            raise ValueError("address is for backend='ray'")
        return Study(Path(_core.study(config, out, **options)))
    if backend == "ray":
        from ._ray import run_study

        return Study(run_study(config, out, address=address, **options))
    raise ValueError(f"backend {backend!r}: use 'local' or 'ray'")
