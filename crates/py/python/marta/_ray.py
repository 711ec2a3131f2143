"""A study on a Ray cluster: every curriculum of the grid becomes three Ray tasks,
stage 1 first and then its two arms (reuse and scratch) from stage 1's folder, plus
one validation task for each validated seed. Each task works in its own folder on its
node and returns that folder's files, which the driver writes into the study folder:
the same layout as a local study, so the same ``study.md``.

A task whose worker dies (a node lost, a process killed) is retried by Ray; on the
same node it resumes from its last episode's checkpoint, elsewhere it starts again,
and either way it gives the same bits (every run is deterministic). A task that
finished removes its folder.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import tempfile
import time
import tomllib
from pathlib import Path

from . import _core

#: The parts of a curriculum, in the order they are submitted: the shared stages
#: first, then each arm.
PART_NAMES = ("first", "reuse", "scratch")
_LOCK = ".lock"


def _need_ray():
    try:
        import ray
    except ImportError:
        raise ImportError(
            "backend='ray' needs Ray: pip install 'marta[ray]' (or pip install ray)"
        ) from None
    return ray


def pack(root: Path, folders: list[str]) -> dict[str, bytes]:
    """The files under ``root/<folder>`` for each folder, by path relative to root."""
    files = {}
    for name in folders:
        for f in sorted((root / name).rglob("*")):
            if f.is_file() and f.name != _LOCK and not f.name.endswith(".part"):
                files[str(f.relative_to(root))] = f.read_bytes()
    return files


def unpack(root: Path, files: dict[str, bytes]) -> None:
    """Writes ``files`` under ``root``, each through a temporary file and a rename."""
    for rel, data in files.items():
        target = root / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".gather")
        tmp.write_bytes(data)
        tmp.replace(target)


def _stages(text: str) -> list[dict]:
    """The curriculum's stage entries as its file declares them (a bare list of files
    is the paper's shape: the first shared, each later one in both arms)."""
    # Without the key, the paper's shape (as the Rust side reads it).
    stages = tomllib.loads(text).get("stages", ["stage1.toml", "stage2.toml", "stage3.toml"])
    out = []
    for k, s in enumerate(stages):
        if isinstance(s, str):
            s = {"name": Path(s).stem, "file": s, "arms": [] if k == 0 else ["reuse", "scratch"]}
        out.append(s)
    return out


def _parts(text: str) -> dict[str, list[str]]:
    """The stage folders each part of the curriculum in ``text`` writes."""
    stages = _stages(text)
    parts = {"first": [s["name"] for s in stages if not s.get("arms")]}
    for arm in PART_NAMES[1:]:
        parts[arm] = [f"{arm}-{s['name']}" for s in stages if arm in s.get("arms", [])]
    return parts


def _configs(curriculum: Path) -> dict[str, bytes]:
    """The curriculum file and its stage files, by name relative to it."""
    text = curriculum.read_bytes()
    files = {curriculum.name: text}
    for s in _stages(text.decode()):
        files[s["file"]] = (curriculum.parent / s["file"]).read_bytes()
    return files


def _scenarios(folder: Path) -> tuple[dict[str, bytes], str]:
    """The scenario files and the stage files they name, by path relative to the
    folder's parent, and the scenario folder's own name there."""
    base = folder.resolve().parent
    files = {}
    for f in sorted(folder.glob("*.toml")):
        files[str(f.resolve().relative_to(base))] = f.read_bytes()
        stage = tomllib.loads(f.read_text()).get("stage")
        if isinstance(stage, str):
            target = (f.parent / stage).resolve()
            try:
                files[str(target.relative_to(base))] = target.read_bytes()
            except ValueError:
                raise ValueError(f"{f}: its stage file {stage} lies outside {base}") from None
    return files, folder.resolve().name


def _workdir(key: str) -> Path:
    return Path(tempfile.gettempdir()) / "marta-ray" / key


def part_task(key, configs, curriculum, run, part, episodes, transport, *inputs):
    """Runs ``part`` of one curriculum in this node's folder for ``key`` (resuming
    what an earlier try left there) and returns the part's files."""
    work = _workdir(key)
    unpack(work / "config", configs)
    # Which process works here now (a retry after a lost worker is another).
    unpack(work, {"worker.pid": str(os.getpid()).encode()})
    out = work / "run"
    for files in inputs:
        unpack(out, files)
    folders = _parts(configs[curriculum].decode())[part]
    started = all((out / d / "config.toml").exists() for d in folders[:1])
    resume = part != "first" or started
    _core.curriculum(str(work / "config" / curriculum), str(out), seed=run["seed"],
                     episodes=episodes, transport=transport, set=run["set"], part=part,
                     resume=resume)
    files = pack(out, folders)
    # Done: the files travel back; a retry after this point starts afresh.
    shutil.rmtree(work, ignore_errors=True)
    return files


def validate_task(key, scenarios, episodes, *inputs):
    """Validates one gathered curriculum; returns ``validation.md`` and ``.csv``."""
    work = _workdir(key)
    files, name = scenarios
    unpack(work / "scenarios", files)
    out = work / "run"
    for files in inputs:
        unpack(out, files)
    _core.validate(str(out), scenarios=str(work / "scenarios" / name), episodes=episodes,
                   force=True)
    files = {n: (out / n).read_bytes() for n in ("validation.md", "validation.csv")}
    shutil.rmtree(work, ignore_errors=True)
    return files


def _key(*parts) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(repr(p).encode() if not isinstance(p, bytes) else p)
    return h.hexdigest()[:16]


class _Bar:
    """A one-line progress count on a terminal; silent otherwise."""

    def __init__(self, total: int):
        self.total, self.done, self.tty = total, 0, sys.stderr.isatty()

    def advance(self, label: str) -> None:
        self.done += 1
        if self.tty:
            print(f"\rstudy on ray: {self.done}/{self.total} tasks, last {label}\x1b[K",
                  end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=sys.stderr)


def run_study(config, out=None, *, address=None, seeds=None, episodes=None,
              scenarios="configs/validate", resume=False, force=False) -> Path:
    """Runs the study of ``config`` on Ray (see the module); returns its folder."""
    ray = _need_ray()
    scenarios = Path(scenarios)
    if not scenarios.is_dir():
        raise FileNotFoundError(f"{scenarios}: no such folder")
    plan = _core.StudyPlan(config, out, seeds=seeds, episodes=episodes, resume=resume,
                           force=force)
    started = time.monotonic()
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False)
    part = ray.remote(num_cpus=1, max_retries=3)(part_task)
    check = ray.remote(num_cpus=1, max_retries=3)(validate_task)
    curriculum = Path(plan.curriculum)
    configs = _configs(curriculum)
    # Validation finds a run's stage folders in its curriculum file.
    declared = {"curriculum.toml": configs[curriculum.name]}
    scenario_files = _scenarios(scenarios)
    pending = {}  # ObjectRef -> (folder, label, finish-after)
    finishing = []
    for run in plan.runs():
        folder = Path(run["out"])
        if (folder / "claims.md").exists():
            if run["validate"] and not (folder / "validation.csv").exists():
                every = _parts(configs[curriculum.name].decode()).values()
                parts = pack(folder, [d for ds in every for d in ds])
                ref = check.remote(_key(folder, "validate", time.time()), scenario_files,
                                   plan.validation_episodes, parts, declared)
                pending[ref] = (folder, f"validate {run['variant']}/seed-{run['seed']}")
            continue
        key = _key(configs, run, plan.episodes, plan.transport)
        args = (configs, curriculum.name, run, None, plan.episodes, plan.transport)

        def submit(name, *inputs, args=args, key=key):
            a = list(args)
            a[3] = name
            return part.remote(_key(key, name), *a, *inputs)

        first = submit("first")
        reuse, scratch = submit("reuse", first), submit("scratch", first)
        label = f"{run['variant']}/seed-{run['seed']}"
        for name, ref in (("first", first), ("reuse", reuse), ("scratch", scratch)):
            pending[ref] = (folder, f"{name} {label}")
        finishing.append(run)
        if run["validate"]:
            ref = check.remote(_key(key, "validate"), scenario_files,
                               plan.validation_episodes, first, reuse, scratch, declared)
            pending[ref] = (folder, f"validate {label}")
    bar = _Bar(len(pending))
    waiting = list(pending)
    try:
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            folder, label = pending[ready[0]]
            unpack(folder, ray.get(ready[0]))
            bar.advance(label)
    except KeyboardInterrupt:
        for ref in waiting:
            ray.cancel(ref, force=True)
        bar.close()
        raise KeyboardInterrupt(
            f"the study on ray was stopped; what finished is in {plan.out}; "
            "resume=True continues it"
        ) from None
    bar.close()
    # Each curriculum's summary, figures and claims, as its local run writes them.
    for run in finishing:
        _core.curriculum(str(curriculum), str(run["out"]), seed=run["seed"],
                         episodes=plan.episodes, transport=plan.transport, set=run["set"],
                         resume=True)
    plan.write(time.monotonic() - started)
    return Path(plan.out)
