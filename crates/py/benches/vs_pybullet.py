"""The whole marta pipeline across processes against PyBullet, side by side at 64².

Each round runs, one after the other:
  * marta    — `marta train configs/stage1.toml --transport processes`: the simulator,
               attention and cognition as separate processes over shared memory, in
               lockstep; its own steps/s, over the time spent in episodes;
  * pybullet — the same scene size in PyBullet (a floor, four walls, ten blocks, a
               three-box Pioneer driving at 0.1 m/s and Marta's eight boxes: 26 boxes),
               each agent step being 4 physics steps of 50 ms and one 64² RGB, depth
               and segmentation image from `getCameraImage` (TinyRenderer, on the CPU),
               the head turning a little every step. Physics and the camera only: no
               attention and no learner.
It prints the median over rounds of each and their ratio.

    .venv/bin/python crates/py/benches/vs_pybullet.py [rounds] [episodes] [steps]

Needs the release binary (`cargo build --release -p marta-cli`; `MARTA_BIN` names
another) and `pybullet` in the venv (`make bench-pybullet` installs it).
"""

import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pybullet as p

ROOT = Path(__file__).resolve().parents[3]
# Another build to compare: MARTA_BIN=path/to/marta.
MARTA = Path(os.environ.get("MARTA_BIN", ROOT / "target" / "release" / "marta"))
STAGE1 = ROOT / "configs" / "stage1.toml"
SIZE = 64


def marta(episodes: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run(
            [str(MARTA), "train", str(STAGE1), "--transport", "processes",
             "--episodes", str(episodes), "--record", "none", "--out", f"{d}/run"],
            capture_output=True, text=True, check=True, cwd=ROOT)
    return float(re.search(r"([\d.]+) steps/s", out.stdout + out.stderr).group(1))


def box(half, pos, mass=0.0, color=(0.6, 0.6, 0.6, 1.0)):
    shape = p.createCollisionShape(p.GEOM_BOX, halfExtents=half)
    visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=color)
    return p.createMultiBody(mass, shape, visual, basePosition=pos)


def scene(rng):
    """26 boxes: the arena of stage 1 and the bodies in it; returns the Pioneer's."""
    box([6, 6, 0.05], [2.5, 0, -0.05])
    for x, y, hx, hy in [(5.5, 0, 0.05, 3), (-0.5, 0, 0.05, 3), (2.5, 3, 3, 0.05), (2.5, -3, 3, 0.05)]:
        box([hx, hy, 0.25], [x, y, 0.25])
    for k in range(10):
        h = rng.uniform(0.05, 0.125)
        color = (0.1, 0.2, 0.9, 1) if k % 2 == 0 else (0.1, 0.8, 0.2, 1)
        box([h, h, h], [rng.uniform(1.0, 5.0), rng.uniform(-2.5, 2.5), h], 0.5, color)
    pioneer = [box([0.2, 0.15, 0.1], [2.0, 0.5, 0.12], 5.0, (0.9, 0.1, 0.1, 1)),
               box([0.05, 0.05, 0.05], [2.0, 0.5, 0.27], 0.2),
               box([0.1, 0.02, 0.02], [2.15, 0.5, 0.2], 0.2)]
    for k in range(8):  # Marta: torso, neck, head, shoulders, arms, base
        box([0.1, 0.1, 0.05 + 0.01 * k], [-0.2, 0.2 * (k % 3 - 1), 0.1 + 0.12 * k])
    return pioneer


def pybullet(steps: int) -> float:
    p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81)
    p.setTimeStep(0.05)
    pioneer = scene(np.random.default_rng(7))
    proj = p.computeProjectionMatrixFOV(fov=45.0, aspect=1.0, nearVal=0.02, farVal=50.0)
    start = time.perf_counter()
    for k in range(steps):
        p.resetBaseVelocity(pioneer[0], linearVelocity=[0.1, 0.0, 0.0])
        for _ in range(4):
            p.stepSimulation()
        yaw = 0.8 * math.sin(0.05 * k)
        eye = [0.0, 0.0, 1.0]
        target = [math.cos(yaw), math.sin(yaw), 0.8]
        view = p.computeViewMatrix(eye, target, [0, 0, 1])
        _, _, rgb, depth, seg = p.getCameraImage(SIZE, SIZE, view, proj,
                                                 renderer=p.ER_TINY_RENDERER)
        np.asarray(rgb)[..., :3].copy(), np.asarray(depth).copy(), np.asarray(seg).copy()
    rate = steps / (time.perf_counter() - start)
    p.disconnect()
    return rate


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 3
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 10
    steps = int(sys.argv[3]) if len(sys.argv) > 3 else 2000
    rates = {"marta processes": [], "pybullet": []}
    for _ in range(rounds):
        rates["marta processes"].append(marta(episodes))
        rates["pybullet"].append(pybullet(steps))
    print(f"64², {rounds} rounds: marta {episodes} stage-1 episodes across processes, "
          f"pybullet {steps} steps (physics + getCameraImage, TinyRenderer)")
    med = {k: statistics.median(v) for k, v in rates.items()}
    for name, r in rates.items():
        print(f"  {name:<16} {med[name]:7.0f} steps/s  (range {min(r):.0f}–{max(r):.0f})")
    print(f"  marta / pybullet: {med['marta processes'] / med['pybullet']:.2f}×")


if __name__ == "__main__":
    main()
