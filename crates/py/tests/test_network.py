"""The network learner from Python: `marta.Agent(learner="network")` in a loop with
`marta.Env` is `marta train` with `cognition.learner = "network"` (the same memory
file, byte for byte), and a network memory's Q-values can be read for given maps."""

from pathlib import Path

import numpy as np
import pytest

import marta

ROOT = Path(__file__).resolve().parents[3]
SHORT = ["cognition.max_steps=40", 'record.episodes="none"']
NETWORK = ["cognition.learner=network", *SHORT]


def python_network_run(stage, episodes, seed):
    """A Python loop of Env and a network Agent; returns the agent."""
    env = marta.Env(stage, images=False, set=SHORT)
    agent = marta.Agent(stage, seed=seed, episodes=episodes, set=SHORT, learner="network")
    obs, info = env.reset(seed=seed)
    for episode in range(1, episodes + 1):
        if episode > 1:
            obs, info = env.reset()
        while (action := agent.act(obs, info)) is not None:
            obs, _, _, _, info = env.step(action)
    return agent


@pytest.mark.parametrize("stage", [1, 3])
def test_a_network_agent_in_python_reproduces_marta_train(tmp_path, stage):
    episodes, seed = 2, 1
    marta.train(ROOT / "configs" / f"stage{stage}.toml", tmp_path / "cli",
                episodes=episodes, seed=seed, set=NETWORK)
    agent = python_network_run(stage, episodes, seed)
    assert agent.learner == "network"
    agent.save(tmp_path / "py.qmem")
    assert (tmp_path / "py.qmem").read_bytes() == \
        (tmp_path / "cli" / f"stage{stage}.qmem").read_bytes()


def test_a_network_memorys_q_values_are_read_for_given_maps(tmp_path):
    marta.train(ROOT / "configs" / "stage1.toml", tmp_path / "run", episodes=2, set=NETWORK)
    memory = tmp_path / "run" / "stage1.qmem"
    agent = marta.Agent(1, memory, mode="test", learner="network")
    maps = np.random.default_rng(3).random((4, 16, 16), dtype=np.float32)
    q = agent.q_values(maps)
    assert q.shape == (4, 10) and q.dtype == np.float32
    assert np.array_equal(q[2], agent.q_values(maps[2]))
    # The same file read again gives the same bits; different maps give different values.
    again = marta.Agent(1, memory, mode="test", learner="network").q_values(maps)
    assert np.array_equal(q, again)
    assert not np.array_equal(q[0], q[1])
    # Entering stage 3, the seven new actions start at exactly zero.
    grown = marta.Agent(3, memory, mode="test", learner="network").q_values(maps)
    assert grown.shape == (4, 17)
    assert np.array_equal(grown[:, :10], q) and not grown[:, 10:].any()
    # A network has no Q-rows to list.
    with pytest.raises(ValueError, match="q_values"):
        marta._core.load_memory(str(memory))


def test_a_memory_file_names_its_learner_and_a_contrary_or_unknown_one_is_refused(tmp_path):
    marta.train(ROOT / "configs" / "stage1.toml", tmp_path / "run", episodes=1, set=NETWORK)
    memory = tmp_path / "run" / "stage1.qmem"
    assert marta.Agent(1, memory, mode="test").learner == "network"
    with pytest.raises(ValueError, match="cognition.learner"):
        marta.Agent(1, memory, learner="table")
    with pytest.raises(ValueError, match="cognition.learner"):
        marta.Agent(1, learner="forest")
