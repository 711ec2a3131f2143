"""Aggregate steps/s of `marta.VectorEnv` with N worlds (stage 1, 64², random actions,
images on) against one `marta.Env`, the median of several rounds.

    .venv/bin/python crates/py/benches/vector_env.py [rounds] [steps per round]
"""

import statistics
import sys
import time

import numpy as np

import marta


def single(steps: int) -> float:
    env = marta.Env(1)
    actions = np.random.default_rng(0).integers(10, size=steps)
    env.reset(seed=1)
    start = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(int(a))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def batched(n: int, steps: int) -> float:
    env = marta.VectorEnv(1, n)
    actions = np.random.default_rng(0).integers(10, size=(steps // n, n))
    env.reset(seed=1)
    start = time.perf_counter()
    for a in actions:
        env.step(a)
    return len(actions) * n / (time.perf_counter() - start)


def main() -> None:
    rounds = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    steps = int(sys.argv[2]) if len(sys.argv) > 2 else 3200
    rates = {"Env": [], **{f"VectorEnv N={n}": [] for n in (1, 4, 16)}}
    for _ in range(rounds):
        rates["Env"].append(single(steps))
        for n in (1, 4, 16):
            rates[f"VectorEnv N={n}"].append(batched(n, steps))
    backend = marta.Env(1).core.backend
    base = statistics.median(rates["Env"])
    print(f"stage 1, 64², {rounds} rounds of {steps} steps, {backend} backend")
    for name, r in rates.items():
        med = statistics.median(r)
        print(f"  {name:<15} {med:7.0f} steps/s  (range {min(r):.0f}–{max(r):.0f}; "
              f"{med / base:4.2f}× Env)")


if __name__ == "__main__":
    main()
