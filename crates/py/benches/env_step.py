"""Env.step throughput at 64² (stage 1) against the Rust lockstep loop, side by side.

Each round runs, on the same episodes of the same run (seed 1):
  * rust     — `python -m marta train --transport inproc` (the Rust lockstep loop:
               simulator, attention and cognition by direct calls); its own steps/s,
               over the time spent in episodes;
  * env+agent — the Python loop of `marta.Env` and `marta.Agent`, which reproduces that
               run bit for bit; steps/s over the loop;
  * env      — `marta.Env.step` alone, with a fixed action sequence (no learner);
  * gym.make+images — env+agent through `gymnasium.make("marta/Stage1-v0")` (its
               checker and order wrappers) with the image keys in every observation.
It prints the median over rounds of each, and each as a share of rust.

    .venv/bin/python crates/py/benches/env_step.py [rounds] [episodes]
"""

import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import marta

ROOT = Path(__file__).resolve().parents[3]
STAGE1 = ROOT / "configs" / "stage1.toml"


def rust(episodes: int) -> float:
    with tempfile.TemporaryDirectory() as d:
        out = subprocess.run(
            [sys.executable, "-m", "marta", "train", str(STAGE1), "--transport", "inproc",
             "--episodes", str(episodes), "--record", "none", "--out", f"{d}/run"],
            capture_output=True, text=True, check=True)
    return float(re.search(r"([\d.]+) steps/s", out.stdout + out.stderr).group(1))


def env_agent(episodes: int, make: bool = False) -> float:
    if make:
        import gymnasium

        env = gymnasium.make("marta/Stage1-v0")
    else:
        env = marta.Env(1, images=False)
    agent = marta.Agent(1, episodes=episodes)
    steps = 0
    start = time.perf_counter()
    obs, info = env.reset(seed=1)
    for episode in range(1, episodes + 1):
        if episode > 1:
            obs, info = env.reset()
        while (action := agent.act(obs, info)) is not None:
            obs, _, _, _, info = env.step(action)
            steps += 1
    return steps / (time.perf_counter() - start)


def env_alone(steps: int) -> float:
    env = marta.Env(1)
    actions = np.random.default_rng(0).integers(10, size=steps)
    env.reset(seed=1)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(int(a))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    episodes = int(sys.argv[2]) if len(sys.argv) > 2 else 20
    rates = {"rust": [], "env+agent": [], "env": [], "gym.make+images": []}
    for _ in range(rounds):
        rates["rust"].append(rust(episodes))
        rates["env+agent"].append(env_agent(episodes))
        rates["env"].append(env_alone(4000))
        rates["gym.make+images"].append(env_agent(episodes, make=True))
    base = statistics.median(rates["rust"])
    backend = marta.Env(1).core.backend
    print(f"stage 1, 64², {rounds} rounds of {episodes} episodes, {backend} backend")
    for name, r in rates.items():
        med = statistics.median(r)
        print(f"  {name:<16} {med:7.0f} steps/s  (range {min(r):.0f}–{max(r):.0f}; "
              f"{100 * med / base:5.1f}% of rust)")


if __name__ == "__main__":
    main()
