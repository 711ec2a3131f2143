"""The Python bindings: rendering and the attention pipeline on numpy arrays."""

from pathlib import Path

import numpy as np
import pytest

import marta

ROOT = Path(__file__).resolve().parents[3]
STAGE1 = str(ROOT / "configs" / "stage1.toml")
STAGE2 = str(ROOT / "configs" / "stage2.toml")


def test_version_is_a_string():
    assert marta.version().count(".") == 2


def test_render_returns_arrays_of_the_stage_resolution():
    out = marta.render(STAGE2, seed=3, steps=2)
    assert out["rgb"].shape == (128, 128, 3) and out["rgb"].dtype == np.uint8
    assert out["depth"].shape == (128, 128) and out["depth"].dtype == np.float32
    assert out["ids"].shape == (128, 128) and out["ids"].dtype == np.uint16
    assert out["backend"] in ("gl", "vulkan")
    # The floor (id 1) fills the lower half, at finite depth; the sky is inf.
    assert (out["ids"][-1] == 1).all()
    assert np.isfinite(out["depth"][-1]).all()
    assert np.isinf(out["depth"][0]).all()


def test_render_is_deterministic():
    a = marta.render(STAGE1, seed=5, steps=10)
    b = marta.render(STAGE1, seed=5, steps=10)
    assert np.array_equal(a["rgb"], b["rgb"]) and np.array_equal(a["ids"], b["ids"])


def test_bad_config_is_a_value_error_naming_file_and_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(Path(STAGE1).read_text().replace("fov_deg = 45.0", "fov_deg = 0.0"))
    with pytest.raises(ValueError, match=r"bad\.toml.*camera\.fov_deg"):
        marta.render(str(bad))


def test_attention_peaks_at_a_red_square():
    rgb = np.full((64, 64, 3), 128, np.uint8)
    rgb[16:24, 24:32] = (255, 0, 0)  # cells (4..5, 6..7)
    depth = np.full((64, 64), 5.0, np.float32)
    out = marta.attention(rgb, depth)
    f_r = out["bottom_up"][0]
    assert out["bottom_up"].shape == (4, 16, 16)
    assert np.unravel_index(np.argmax(f_r), f_r.shape) == (4, 6)
    assert out["winner"] == 4 * 16 + 6
    assert not out["winner_top_down"]
    assert (out["attentional"] == 1.0).all()
    np.testing.assert_allclose(out["salience"], out["combined"])


def test_attention_on_a_rendered_frame_and_top_down_colour():
    frame = marta.render(STAGE1, seed=2)
    out = marta.attention(frame["rgb"], frame["depth"], emphasis="color")
    assert 0.0 <= out["combined"].min() and out["combined"].max() <= 1.0
    assert set(np.unique(out["top_down"])) <= {0.0, 0.25, 0.5, 0.75, 1.0}


def test_attention_rejects_bad_shapes_and_names():
    rgb = np.zeros((60, 64, 3), np.uint8)
    with pytest.raises(ValueError):
        marta.attention(rgb, np.zeros((60, 64), np.float32))
    with pytest.raises(ValueError, match="emphasis"):
        marta.attention(np.zeros((64, 64, 3), np.uint8), np.zeros((64, 64), np.float32), emphasis="smell")
