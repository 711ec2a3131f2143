"""The wall time of each task a study on Ray runs, one at a time on this machine:
stage 1, the reuse arm, the scratch arm (the default stage files, inproc, nothing
recorded, seed 1) and one validation at 20 episodes per experiment.

    .venv/bin/python crates/py/benches/study_tasks.py [out folder]
"""

import sys
import tempfile
import time
from pathlib import Path

from marta import _core

ROOT = Path(__file__).resolve().parents[3]


def main() -> None:
    out = sys.argv[1] if len(sys.argv) > 1 else f"{tempfile.mkdtemp()}/run"
    for part in ["first", "reuse", "scratch"]:
        t = time.perf_counter()
        _core.curriculum(str(ROOT / "configs" / "curriculum.toml"), out, seed=1,
                         transport="inproc", set=['record.episodes="none"'], part=part,
                         resume=part != "first")
        print(f"{part:<9} {time.perf_counter() - t:6.1f} s", flush=True)
    t = time.perf_counter()
    _core.validate(out, scenarios=str(ROOT / "configs" / "validate"), episodes=20, force=True)
    print(f"validate  {time.perf_counter() - t:6.1f} s")


if __name__ == "__main__":
    main()
