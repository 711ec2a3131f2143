"""`marta.train` is `marta train`: the same files, bit for bit; Ctrl-C leaves a run
that `resume=True` finishes into the uninterrupted one; bad input is an exception."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import marta

ROOT = Path(__file__).resolve().parents[3]
MARTA = ROOT / "target" / "release" / "marta"
STAGE1 = ROOT / "configs" / "stage1.toml"
SHORT = ["cognition.max_steps=50", "record.episodes=\"none\""]


def cli_train(out, episodes):
    if not MARTA.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "marta-cli"], cwd=ROOT, check=True)
    args = [str(MARTA), "train", str(STAGE1), "--episodes", str(episodes), "--transport",
            "inproc", "--out", str(out)]
    for s in SHORT:
        args += ["--set", s]
    subprocess.run(args, check=True, env={**os.environ, "RUST_LOG": "warn"}, capture_output=True)


def files(run):
    return {n: (run / n).read_bytes() for n in ["metrics.csv", "stage1.qmem"]}


def test_train_gives_the_command_lines_bits(tmp_path):
    run = marta.train(STAGE1, tmp_path / "py", episodes=4, set=SHORT)
    assert isinstance(run, marta.Run) and len(run.metrics) == 4
    cli_train(tmp_path / "cli", 4)
    assert files(tmp_path / "py") == files(tmp_path / "cli")


def test_ctrl_c_leaves_a_run_that_resumes_into_the_uninterrupted_one(tmp_path):
    out = tmp_path / "stopped"
    script = (f"import marta\nmarta.train({str(STAGE1)!r}, {str(out)!r}, episodes=60, "
              f"set={SHORT!r})\n")
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (out / "metrics.csv").exists() or len((out / "metrics.csv").read_text().splitlines()) < 3:
        assert time.time() < deadline and child.poll() is None
        time.sleep(0.01)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode != 0 and "KeyboardInterrupt" in err, err
    assert "interrupted before episode" in err and "lost sys.stderr" not in err, err
    done = len(marta.load_run(out).metrics)
    assert 2 <= done < 60
    # Resuming in this interpreter: the stop already handled does not stop it again.
    run = marta.train(STAGE1, out, episodes=60, set=SHORT, resume=True)
    assert len(run.metrics) == 60
    cli_train(tmp_path / "whole", 60)
    assert files(out) == files(tmp_path / "whole")


def test_bad_input_to_train_is_a_clear_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        marta.train(tmp_path / "none.toml", tmp_path / "a")
    with pytest.raises(ValueError, match="transport"):
        marta.train(STAGE1, tmp_path / "b", transport="carrier-pigeon")
    with pytest.raises(ValueError, match="nope"):
        marta.train(STAGE1, tmp_path / "c", episodes=1, set=["physics.nope=1"])
    with pytest.raises(TypeError):
        marta.train(STAGE1, tmp_path / "d", episodes="many")
    marta.train(STAGE1, tmp_path / "e", episodes=1, set=SHORT)
    with pytest.raises(ValueError, match="--resume"):
        marta.train(STAGE1, tmp_path / "e", episodes=1, set=SHORT)
