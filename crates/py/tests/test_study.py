"""The entry points from Python: `marta.curriculum`, `marta.validate`, `marta.claims`
and `marta.study` give what the command line gives; a study on a local Ray gives the
local study's `study.md`, also when a task's worker is killed mid-run."""

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import marta

ROOT = Path(__file__).resolve().parents[3]
SCENARIOS = ROOT / "configs" / "validate"


def study_file(tmp_path, steps=30):
    text = f"""
curriculum = "{ROOT / 'configs' / 'curriculum.toml'}"
seeds = 2
first_seed = 1
jobs = 2
transport = "inproc"
validation_episodes = 2
validation_seeds = 1
out = "{tmp_path / 'study'}"

[[variant]]
name = "default"
about = "The defaults, with short episodes."
set = {{ "cognition.max_steps" = {steps} }}

[[variant]]
name = "curiosity-off"
about = "No curiosity drive, with short episodes."
set = {{ "cognition.max_steps" = {steps}, "cognition.curiosity_mode" = "off" }}
"""
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


def page(study):
    """study.md without its one line that differs between invocations."""
    return [l for l in study.page.splitlines() if not l.startswith("Wall time")]


@pytest.fixture(scope="module")
def ray_cluster():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_curriculum_validate_and_claims_are_the_command_lines(tmp_path):
    short = ["cognition.max_steps=30"]
    run = marta.curriculum(ROOT / "configs" / "curriculum.toml", tmp_path / "py", episodes=2,
                           transport="inproc", set=short)
    assert sorted(run.parts) == ["reuse-stage2", "reuse-stage3", "scratch-stage2",
                                 "scratch-stage3", "stage1"]
    assert (tmp_path / "py" / "claims.md").exists()
    cli = [sys.executable, "-m", "marta", "curriculum", str(ROOT / "configs" / "curriculum.toml"),
           "--episodes", "2", "--transport", "inproc", "--set", short[0], "--out",
           str(tmp_path / "cli")]
    done = subprocess.run(cli, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for part in run.parts:
        for name in ("metrics.csv", f"stage{part[-1]}.qmem"):
            assert (tmp_path / "py" / part / name).read_bytes() == \
                (tmp_path / "cli" / part / name).read_bytes()
    assert (tmp_path / "py" / "claims.md").read_bytes() == \
        (tmp_path / "cli" / "claims.md").read_bytes()
    verdicts = marta.validate(tmp_path / "py", scenarios=SCENARIOS, episodes=1,
                              experiment="1A")
    assert list(verdicts["experiment"]) == ["1A"]
    assert (tmp_path / "py" / "validation.md").exists()
    with pytest.raises(ValueError, match="validation.md"):
        marta.validate(tmp_path / "py", scenarios=SCENARIOS, episodes=1, experiment="1A")
    claims = marta.claims(tmp_path / "py")
    assert list(claims["claim"]) == list(range(1, 9))
    assert claims["holds"].dtype == bool and (claims["seeds"] == 1).all()


def test_python_m_marta_is_the_command_line():
    out = subprocess.run([sys.executable, "-m", "marta", "--version"], capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == f"marta {marta.version()}"
    bad = subprocess.run([sys.executable, "-m", "marta", "train", "nope.toml"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "nope.toml" in bad.stderr


def test_bad_entry_arguments_are_clear_exceptions(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        marta.curriculum(tmp_path / "nope.toml")
    with pytest.raises(ValueError, match="part `half`"):
        marta.curriculum(ROOT / "configs" / "curriculum.toml", tmp_path / "c", part="half")
    with pytest.raises(ValueError, match="transport `pigeon`"):
        marta.curriculum(ROOT / "configs" / "curriculum.toml", tmp_path / "c",
                         transport="pigeon")
    with pytest.raises(TypeError, match="config must be a path"):
        marta.study(3)
    with pytest.raises(ValueError, match="backend 'slurm'"):
        marta.study(study_file(tmp_path), backend="slurm")
    with pytest.raises(ValueError, match="at least one"):
        marta.claims()
    with pytest.raises(FileNotFoundError, match="missing"):
        marta.claims(tmp_path / "missing")


def test_without_ray_the_ray_backend_says_what_to_install(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` fails as if not installed
    with pytest.raises(ImportError, match=r"pip install 'marta\[ray\]'"):
        marta.study(study_file(tmp_path), tmp_path / "r", backend="ray", episodes=2,
                    scenarios=SCENARIOS)


@pytest.fixture(scope="module")
def local_study(tmp_path_factory):
    """The study of `study_file` (60-step episodes, 8 per stage) run locally."""
    tmp = tmp_path_factory.mktemp("local")
    config = study_file(tmp, steps=60)
    return config, marta.study(config, tmp / "local", episodes=8, scenarios=SCENARIOS)


def test_a_study_on_ray_gives_the_local_study(tmp_path, ray_cluster, local_study):
    config, local = local_study
    on_ray = marta.study(config, tmp_path / "ray", episodes=8, scenarios=SCENARIOS,
                         backend="ray")
    assert page(on_ray) == page(local)
    assert on_ray.table.equals(local.table)
    for variant in ("default", "curiosity-off"):
        for seed in (1, 2):
            for part in ("stage1", "reuse-stage3", "scratch-stage3"):
                a = local.path / variant / f"seed-{seed}" / part / "metrics.csv"
                b = on_ray.path / variant / f"seed-{seed}" / part / "metrics.csv"
                assert a.read_bytes() == b.read_bytes()
    assert (on_ray.path / "default" / "seed-1" / "validation.csv").read_bytes() == \
        (local.path / "default" / "seed-1" / "validation.csv").read_bytes()


def test_a_ray_task_killed_mid_run_is_retried_from_its_checkpoint(tmp_path, ray_cluster,
                                                                   local_study):
    import tempfile

    config, local = local_study
    work = Path(tempfile.gettempdir()) / "marta-ray"
    before = set(work.glob("*")) if work.exists() else set()
    killed, retry = [], []

    def kill_one_worker():
        deadline = time.time() + 120
        while time.time() < deadline and not killed:
            for d in set(work.glob("*")) - before:
                metrics = d / "run" / "stage1" / "metrics.csv"
                pid = d / "worker.pid"
                rows = len(metrics.read_text().splitlines()) if metrics.exists() else 0
                if rows >= 3 and pid.exists():
                    os.kill(int(pid.read_text()), signal.SIGKILL)
                    killed.append((d, int(pid.read_text()), rows))
                    break
            time.sleep(0.002)
        # Watch the retry in the same folder until it is done (and removes it).
        while killed and time.time() < deadline:
            d, dead, rows = killed[0]
            try:
                now = int((d / "worker.pid").read_text())
                seen = len((d / "run" / "stage1" / "metrics.csv").read_text().splitlines())
            except (FileNotFoundError, ValueError):
                if not d.exists():
                    return
                continue
            if now != dead:
                retry.append((now, seen))
            time.sleep(0.002)

    killer = threading.Thread(target=kill_one_worker)
    killer.start()
    # Another folder, so the tasks are new ones (their folders are keyed by the run).
    on_ray = marta.study(config, tmp_path / "ray", episodes=8, scenarios=SCENARIOS,
                         backend="ray")
    killer.join()
    assert killed, "no stage-1 task was caught mid-run"
    _, _, rows_at_kill = killed[0]
    assert retry, "no retry was seen in the killed task's folder"
    # The retry resumed: the episodes written before the kill were never lost.
    assert min(rows for _, rows in retry) >= rows_at_kill
    assert page(on_ray) == page(local)


def test_ctrl_c_stops_a_curriculum_into_one_that_resumes(tmp_path):
    out = tmp_path / "stopped"
    cur = ROOT / "configs" / "curriculum.toml"
    short = ["cognition.max_steps=30"]
    script = (f"import marta\nmarta.curriculum({str(cur)!r}, {str(out)!r}, episodes=40, "
              f"transport='inproc', set={short!r})\n")
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    metrics = out / "stage1" / "metrics.csv"
    deadline = time.time() + 120
    while not metrics.exists() or len(metrics.read_text().splitlines()) < 3:
        assert time.time() < deadline and child.poll() is None
        time.sleep(0.01)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode != 0 and "KeyboardInterrupt" in err, err
    assert not (out / "claims.md").exists()
    run = marta.curriculum(cur, out, episodes=40, transport="inproc", set=short, resume=True)
    whole = marta.curriculum(cur, tmp_path / "whole", episodes=40, transport="inproc",
                             set=short)
    for part in run.parts:
        assert (out / part / "metrics.csv").read_bytes() == \
            (whole.path / part / "metrics.csv").read_bytes()
    assert (out / "claims.md").read_bytes() == (whole.path / "claims.md").read_bytes()
