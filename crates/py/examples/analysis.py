"""A worked analysis of a curriculum run: learning curves, reuse against scratch, the
Q-values of the most visited states, and a recorded frame beside its salience map.

    python crates/py/examples/analysis.py runs/curriculum plots/analysis

writes ``curves.png``, ``reuse-vs-scratch.png``, ``q-values.png`` and ``frame.png``
into the output folder and prints the tables it draws.
"""

import sys
from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import marta


def main(run_dir: str, out_dir: str) -> None:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    run = marta.load_run(run_dir)

    # 1. Steps per episode of every part, as in the paper's figure.
    run.plot(out / "curves.png")

    # 2. Reuse against scratch: mean steps per episode of stages 2 and 3.
    m = run.metrics
    arms = m[m["part"] != "stage1"].copy()
    arms["arm"] = arms["part"].str.split("-").str[0]
    table = arms.pivot_table(index="stage", columns="arm", values="steps", aggfunc="mean")
    print("mean steps per episode\n", table.round(1), sep="")
    ax = table.plot.bar(rot=0, figsize=(5, 3.5))
    ax.set_ylabel("mean steps per episode")
    ax.figure.tight_layout()
    ax.figure.savefig(out / "reuse-vs-scratch.png", dpi=120)
    plt.close(ax.figure)

    # 3. The Q-values of the states the recorded stage-3 episode visited most.
    states, q = run.memory(3)
    row_of = {int(s): i for i, s in enumerate(states)}
    stage3 = [f for f in run.recordings() if f.parent.parent.name == "reuse-stage3"]
    visits = Counter(s["state"] for f in stage3 for s in run.frames(f, channels=[]))
    top = [s for s, _ in visits.most_common() if s in row_of][:5]
    fig, ax = plt.subplots(figsize=(8, 3))
    image = ax.imshow(q[[row_of[s] for s in top]], aspect="auto", cmap="viridis")
    ax.set_yticks(range(len(top)), [f"state {s} ({visits[s]}×)" for s in top])
    ax.set_xticks(range(q.shape[1]), [str(k + 1) for k in range(q.shape[1])])
    ax.set_xlabel("action id")
    fig.colorbar(image, ax=ax, label="Q")
    fig.tight_layout()
    fig.savefig(out / "q-values.png", dpi=120)
    plt.close(fig)
    print("most visited states:", top)

    # 4. A recorded frame beside its salience map, the winner marked.
    step = next(s for s in run.frames(stage3[0]) if "rgb" in s and "salience" in s)
    fig, (left, right) = plt.subplots(1, 2, figsize=(7, 3.5))
    left.imshow(step["rgb"])
    left.set_title(f"episode {step['episode']}, step {step['step']}")
    right.imshow(step["salience"], cmap="magma")
    right.set_title("salience")
    if step["winner"] is not None:
        row, col = divmod(step["winner"], 16)
        right.plot(col, row, "c+", markersize=14)
    for a in (left, right):
        a.axis("off")
    fig.tight_layout()
    fig.savefig(out / "frame.png", dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: analysis.py RUN_DIR OUT_DIR")
    main(sys.argv[1], sys.argv[2])
