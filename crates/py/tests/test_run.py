"""Reading runs made by the command line: metrics into pandas, memory into numpy,
recorded frames into numpy (checked against the `mcap` package's own decoding), the
learning-curve plot, and clear errors for what is not a run."""

import os
import sys
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from mcap.reader import make_reader

import marta

ROOT = Path(__file__).resolve().parents[3]
MARTA = ROOT / "target" / "release" / "marta"
ENV = {**os.environ, "RUST_LOG": "warn"}


def cli(*args):
    if not MARTA.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "marta-cli"], cwd=ROOT, check=True)
    done = subprocess.run([str(MARTA), *map(str, args)], env=ENV, capture_output=True, text=True)
    # A failure shows what marta printed, not only its exit code.
    assert done.returncode == 0, f"marta {args[0]} exited {done.returncode}:\n{done.stderr}"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "stage1"
    cli("train", ROOT / "configs" / "stage1.toml", "--episodes", "3", "--transport",
        "inproc", "--out", out, "--record", "last")
    return out


@pytest.fixture(scope="module")
def curriculum(tmp_path_factory):
    out = tmp_path_factory.mktemp("curriculum") / "c"
    cli("curriculum", ROOT / "configs" / "curriculum.toml", "--out", out, "--episodes", "2")
    return out


def test_the_metrics_are_the_csv_with_its_part(run):
    r = marta.load_run(run)
    m = r.metrics
    csv = pd.read_csv(run / "metrics.csv", keep_default_na=False)
    assert list(m.columns) == ["part", *csv.columns]
    assert len(m) == 3 and (m["part"] == "").all()
    assert m["steps"].tolist() == csv["steps"].tolist()
    assert m["episode"].tolist() == [1, 2, 3]


def test_the_memory_has_a_row_per_state_the_run_counted(run):
    r = marta.load_run(run)
    states, q = r.memory(1)
    assert states.dtype == np.uint16 and q.dtype == np.float32
    assert q.shape == (len(states), 10)
    assert len(np.unique(states)) == len(states)
    assert len(states) == r.metrics["rows_total"].iloc[-1]
    # Learning moved some values off their start.
    assert np.count_nonzero(q) > 0


def test_frames_are_the_recorded_images(run):
    r = marta.load_run(run)
    [rec] = r.recordings()
    assert rec.name == "stage1-ep3.mcap"
    steps = list(r.frames(rec.name))
    assert len(steps) == r.metrics["steps"].iloc[-1] + 1
    assert [s["step"] for s in steps] == list(range(len(steps)))
    first = steps[0]
    assert first["rgb"].shape == (64, 64, 3) and first["rgb"].dtype == np.uint8
    assert first["depth"].shape == (64, 64) and first["depth"].dtype == np.float32
    assert first["salience"].shape == (16, 16)
    assert first["winner"] is None or 0 <= first["winner"] < 256
    # The same bytes as the mcap package reads from the file.
    with open(rec, "rb") as f:
        raw = [m.data for _s, c, m in make_reader(f).iter_messages(topics=["/camera/rgb"])]
    assert len(raw) == len(steps)
    for s, proto in zip(steps, raw):
        assert s["rgb"].tobytes() in proto
    only = next(r.frames(rec, channels=["/camera/depth"]))
    assert "depth" in only and "rgb" not in only and "salience" not in only


def test_a_curriculum_is_read_part_by_part(curriculum):
    r = marta.load_run(curriculum)
    assert sorted(r.parts) == ["reuse-stage2", "reuse-stage3", "scratch-stage2",
                               "scratch-stage3", "stage1"]
    assert len(r.metrics) == 10
    _, q3 = r.memory(3)
    assert q3.shape[1] == 17
    scratch, _ = r.memory(2, arm="scratch")
    reuse, _ = r.memory(2)
    stage1, _ = r.memory(1)
    # Reuse carries every row of stage 1 forward; scratch starts empty, so its rows
    # are only those its own episodes met (their count may equal reuse's by chance).
    assert set(stage1.tolist()) <= set(reuse.tolist())
    assert len(reuse) >= len(stage1) and len(scratch) > 0


def test_the_plot_is_written(run, tmp_path):
    png = tmp_path / "curves.png"
    marta.load_run(run).plot(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_what_is_not_a_run_is_a_clear_error(run, tmp_path):
    with pytest.raises(FileNotFoundError, match="no such folder"):
        marta.load_run(tmp_path / "absent")
    with pytest.raises(ValueError, match="not a run"):
        marta.load_run(tmp_path)
    with pytest.raises(TypeError):
        marta.load_run(3)
    r = marta.load_run(run)
    with pytest.raises(ValueError, match="unknown stage"):
        r.memory(4)
    with pytest.raises(ValueError, match="unknown channel"):
        next(r.frames(r.recordings()[0], channels=["/nope"]))
    bad = tmp_path / "bad.qmem"
    bad.write_bytes(b"not a memory")
    with pytest.raises(ValueError, match="bad.qmem"):
        marta._core.load_memory(str(bad))
    with pytest.raises(FileNotFoundError):
        marta._core.load_memory(str(tmp_path / "none.qmem"))
    notmcap = tmp_path / "x.mcap"
    notmcap.write_bytes(b"hello")
    with pytest.raises(ValueError, match="x.mcap"):
        next(r.frames(notmcap))
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metrics.csv").write_text("stage,episode\n1,x\n")
    with pytest.raises(ValueError, match="metrics.csv"):
        marta.load_run(broken).metrics


def test_the_worked_example_runs_and_writes_its_pngs(curriculum, tmp_path):
    example = ROOT / "crates" / "py" / "examples" / "analysis.py"
    done = subprocess.run([sys.executable, str(example), str(curriculum), str(tmp_path)],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    for name in ["curves.png", "reuse-vs-scratch.png", "q-values.png", "frame.png"]:
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG", name
    assert "mean steps per episode" in done.stdout


def test_load_study_gives_the_table_of_study_md(tmp_path):
    out = tmp_path / "study"
    spec = tmp_path / "study.toml"
    spec.write_text(
        f'curriculum = "{ROOT / "configs" / "curriculum.toml"}"\nseeds = 1\nepisodes = 3\n'
        f'jobs = 2\nvalidation_episodes = 1\nout = "{out}"\n'
        '[[variant]]\nname = "reward"\nabout = "curiosity on the reward"\n'
        'set = { "cognition.curiosity_mode" = "reward" }\n')
    cli("study", spec, "--scenarios", ROOT / "configs" / "validate")
    table = marta.load_study(out)
    assert list(table["variant"]) == ["reward"]
    assert table["settings"].iloc[0] == "cognition.curiosity_mode=\"reward\""
    page = (out / "study.md").read_text()
    for _, row in table.iterrows():
        held = sum(bool(row[f"claim_{k}"]) for k in range(1, 9))
        assert row["claims_held"] == held
        # The same line as study.md's.
        line = next(l for l in page.splitlines() if l.startswith(f"| {row['variant']} |"))
        assert f"| {held}/8 |" in line
        assert f"{row['claim_1_greater']:.0f}/{row['claim_1_smaller']:.0f}" in line
    with pytest.raises(FileNotFoundError):
        marta.load_study(tmp_path / "absent")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="not a study"):
        marta.load_study(tmp_path / "empty")
