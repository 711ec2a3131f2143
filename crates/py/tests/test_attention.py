"""The stateful attention of Python against the attention actor: fed the frames an
actor saw (read back from a recording), `marta.Attention` gives the same maps and
winners, bit for bit, step after step."""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import marta

ROOT = Path(__file__).resolve().parents[3]
MARTA = ROOT / "target" / "release" / "marta"
STAGE1 = ROOT / "configs" / "stage1.toml"


@pytest.fixture(scope="module")
def recorded_steps(tmp_path_factory):
    if not MARTA.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "marta-cli"], cwd=ROOT, check=True)
    out = tmp_path_factory.mktemp("att") / "run"
    done = subprocess.run(
        [str(MARTA), "train", str(STAGE1), "--episodes", "4", "--transport", "processes",
         "--out", str(out), "--record", "all"],
        env={**os.environ, "RUST_LOG": "warn"}, capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stderr
    run = marta.load_run(out)
    episodes = [list(run.frames(f)) for f in run.recordings()]
    longest = max(episodes, key=len)
    assert len(longest) > 60, [len(e) for e in episodes]
    return longest


def test_attention_over_60_steps_matches_the_actor_bit_for_bit(recorded_steps):
    att = marta.attention.Attention(str(STAGE1))
    moved = 0
    for s in recorded_steps[:60]:
        out = att.step(s["rgb"], s["depth"], head=(s["yaw"], s["pitch"]))
        for key in ("salience", "combined", "attentional"):
            assert out[key].tobytes() == s[key].tobytes(), (s["step"], key)
        assert out["winner"] == s["winner"], s["step"]
        moved += int(not np.array_equal(s["rgb"], recorded_steps[0]["rgb"]))
    # The frames changed: the check followed a moving head, not one image.
    assert moved > 30


def test_inhibition_of_return_carries_over_steps_and_reset_forgets_it(recorded_steps):
    first = recorded_steps[0]
    att = marta.Attention(str(STAGE1))
    outs = [att.step(first["rgb"], first["depth"]) for _ in range(25)]
    a = outs[0]
    # The same frame again and again: after its delay, the trace of the earlier
    # winners changes the attentional map.
    assert not all(np.array_equal(o["attentional"], a["attentional"]) for o in outs[1:])
    att.reset()
    c = att.step(first["rgb"], first["depth"])
    assert np.array_equal(a["salience"], c["salience"]) and a["winner"] == c["winner"]
    # The one-shot function is a fresh system every call.
    d = marta.attention(first["rgb"], first["depth"])
    assert np.array_equal(d["salience"], a["salience"])


def test_bad_input_to_attention_is_a_clear_error(recorded_steps, tmp_path):
    s = recorded_steps[0]
    att = marta.Attention()
    with pytest.raises(TypeError):
        att.step(s["rgb"].astype(np.float32), s["depth"])
    with pytest.raises(ValueError, match="rgb must be"):
        att.step(s["rgb"][:, :, :2].copy(), s["depth"])
    with pytest.raises(ValueError, match="multiple"):
        att.step(np.zeros((20, 20, 3), np.uint8), np.zeros((20, 20), np.float32))
    with pytest.raises(ValueError, match="control key"):
        att.step(s["rgb"], s["depth"], control={"emphasis": "color", "gaol_color": (1, 2, 3)})
    with pytest.raises(ValueError, match="emphasis"):
        att.step(s["rgb"], s["depth"], control={"emphasis": "smell"})
    with pytest.raises(FileNotFoundError):
        marta.Attention(str(tmp_path / "none.toml"))
    bad = tmp_path / "bad.toml"
    bad.write_text("stage = 1\n[attention]\nnope = 1\n")
    with pytest.raises(ValueError, match="bad.toml"):
        marta.Attention(str(bad))
