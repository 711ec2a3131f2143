"""Recordings read from Python with the `mcap` package and its protobuf decoder, and
converted by Rerun's own loader."""

import os
import subprocess
import sys
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

ROOT = Path(__file__).resolve().parents[3]
MARTA = ROOT / "target" / "release" / "marta"
RERUN = Path(sys.executable).parent / "rerun"


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    if not MARTA.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "marta-cli"], cwd=ROOT, check=True)
    run = tmp_path_factory.mktemp("run")
    done = subprocess.run(
        [str(MARTA), "train", str(ROOT / "configs" / "stage1.toml"), "--episodes", "2",
         "--transport", "inproc", "--out", str(run), "--record", "last"],
        env={**os.environ, "RUST_LOG": "warn"}, capture_output=True, text=True,
    )
    assert done.returncode == 0, done.stderr
    steps = int((run / "metrics.csv").read_text().splitlines()[2].split(",")[2])
    return run / "recordings" / "stage1-ep2.mcap", steps


def test_every_message_decodes_with_the_protobuf_support(recording):
    path, steps = recording
    counts = Counter()
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _message, proto in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if schema.name == "foxglove.RawImage":
                side, encoding, bpp = {
                    "/camera/rgb": (64, "rgb8", 3),
                    "/camera/depth": (64, "32FC1", 4),
                    "/camera/ids": (64, "16UC1", 2),
                }.get(channel.topic, (16, "32FC1", 4))
                assert (proto.width, proto.height, proto.encoding) == (side, side, encoding)
                assert len(proto.data) == side * side * bpp
            if channel.topic == "/agent/step":
                assert len(proto.q_values) == 10 and proto.stage == 1
        summary = reader.get_summary()
    # One message per step the agent saw, the step that ended the episode included.
    assert counts["/camera/rgb"] == counts["/agent/step"] == counts["/tf"] == steps + 1
    assert counts["/agent/episode"] == 1
    assert summary.statistics.message_count == sum(counts.values())


def test_rerun_converts_the_recording_with_its_images(recording, tmp_path):
    path, _ = recording
    rrd = tmp_path / "episode.rrd"
    subprocess.run([str(RERUN), "mcap", "convert", str(path), "-o", str(rrd)],
                   check=True, capture_output=True)
    printed = subprocess.run([str(RERUN), "rrd", "print", str(rrd)],
                             check=True, capture_output=True, text=True).stdout
    for entity in ("/camera/rgb", "/camera/depth", "/attention/salience"):
        lines = [l for l in printed.splitlines() if f" - {entity} - " in l]
        assert any("Image:buffer" in l for l in lines), f"{entity}: {lines}"
