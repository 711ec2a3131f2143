"""Reading a run folder: its metrics as a pandas DataFrame, its procedural memory as
numpy arrays, its recordings' steps as dicts of numpy arrays, and its learning
curves as a matplotlib figure.

A run folder is either one stage's run (``marta train``: ``metrics.csv``,
``stage<N>.qmem``, ``recordings/``) or a curriculum (``marta curriculum``: one such
folder per part, ``stage1``, ``reuse-stage2``, ``scratch-stage3`` and so on).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Iterator, Optional, Sequence

from . import _core

_PART = re.compile(r"^(?:(?P<arm>[a-z]+)-)?stage(?P<stage>[123])$")


class Run:
    """A run folder, read on demand."""

    def __init__(self, path: Path, parts: dict[str, Path]):
        self.path = path
        #: Each part's folder, by name (``""`` for a one-stage run).
        self.parts = parts

    def __repr__(self) -> str:
        return f"Run({str(self.path)!r}, parts={sorted(self.parts)})"

    @property
    def metrics(self):
        """Every episode of every part, one row each, as a pandas DataFrame with the
        columns of ``metrics.csv`` and ``part`` (the folder it came from)."""
        import pandas as pd

        frames = []
        for name, folder in sorted(self.parts.items()):
            file = folder / "metrics.csv"
            _core.check_metrics(str(file))
            df = pd.read_csv(file, keep_default_na=False)
            df.insert(0, "part", name)
            frames.append(df)
        return pd.concat(frames, ignore_index=True)

    def memory(self, stage: int, arm: str = "reuse"):
        """The final procedural memory of ``stage`` as ``(states, q)``: ``uint16[n]``
        and ``float32[n, actions]``. In a curriculum, stages 2 and 3 come from
        ``arm`` (``"reuse"`` or ``"scratch"``)."""
        if not isinstance(stage, int) or stage not in (1, 2, 3):
            raise ValueError(f"unknown stage {stage!r}: 1, 2 or 3")
        return _core.load_memory(str(self._part_of(stage, arm) / f"stage{stage}.qmem"), stage)

    def recordings(self) -> list[Path]:
        """Every finished recording of the run, in name order."""
        return sorted(
            f for folder in self.parts.values() for f in (folder / "recordings").glob("*.mcap")
        )

    def frames(self, file, channels: Optional[Sequence[str]] = None) -> Iterator[dict]:
        """The steps of recording ``file`` (a path, or a name among
        :meth:`recordings`), each a dict of its log fields and numpy images, kept to
        ``channels`` (topics such as ``"/camera/rgb"``) when given."""
        path = Path(file)
        if not path.exists():
            named = [f for f in self.recordings() if f.name == str(file)]
            path = named[0] if named else path
        wanted = None if channels is None else [str(c) for c in channels]
        yield from _core.read_frames(str(path), wanted)

    def plot(self, path=None):
        """Learning curves like the paper's: steps per episode of every part, with a
        moving average. Saved to ``path`` when given; returns the figure."""
        import matplotlib

        if path is not None:
            matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        m = self.metrics
        fig, ax = plt.subplots(figsize=(8, 4.5))
        for name, rows in m.groupby("part", sort=True):
            label = name or f"stage {rows['stage'].iloc[0]}"
            line = ax.plot(rows["episode"], rows["steps"], alpha=0.3, linewidth=0.8)[0]
            smooth = rows["steps"].rolling(10, min_periods=1).mean()
            ax.plot(rows["episode"], smooth, color=line.get_color(), label=label)
        ax.set_xlabel("episode")
        ax.set_ylabel("steps")
        ax.legend()
        fig.tight_layout()
        if path is not None:
            fig.savefig(path, dpi=120)
        return fig

    def _part_of(self, stage: int, arm: str) -> Path:
        if "" in self.parts:
            return self.parts[""]
        name = "stage1" if stage == 1 else f"{arm}-stage{stage}"
        if name not in self.parts:
            raise ValueError(f"{self.path}: no part {name!r} (it has {sorted(self.parts)})")
        return self.parts[name]


def load_run(path) -> Run:
    """The run in folder ``path``: one stage's run or a curriculum. A folder that is
    neither is ``FileNotFoundError`` (missing) or ``ValueError``."""
    if not isinstance(path, (str, Path)):
        raise TypeError(f"load_run takes a path, not {type(path).__name__}")
    root = Path(path)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: no such folder")
    if (root / "metrics.csv").exists():
        return Run(root, {"": root})
    parts = {
        d.name: d
        for d in root.iterdir()
        if d.is_dir() and _PART.match(d.name) and (d / "metrics.csv").exists()
    }
    if not parts:
        raise ValueError(f"{root}: not a run (no metrics.csv, and no stage folders holding one)")
    return Run(root, parts)


def load_study(path):
    """The table of study folder ``path`` (made by ``marta study``) as a pandas
    DataFrame, one row per variant: ``variant``, ``settings``, ``claims_held``, for
    each claim k ``claim_k`` (holds), ``claim_k_greater`` and ``claim_k_smaller`` (the
    means compared), and ``validation_passed`` of ``validation_total``."""
    import pandas as pd

    if not isinstance(path, (str, Path)):
        raise TypeError(f"load_study takes a path, not {type(path).__name__}")
    return pd.DataFrame(_core.study_table(str(path)))
