"""`marta.Env` is a Gymnasium environment on the same Rust world, and `marta.Env` +
`marta.Agent` in a Python loop is `marta train`: the same `metrics.csv`, value for
value, and the same memory file, byte for byte."""

from pathlib import Path

import gymnasium
import numpy as np
import pandas as pd
import pytest
from gymnasium.utils.env_checker import check_env

import marta

ROOT = Path(__file__).resolve().parents[3]


@pytest.mark.parametrize("stage", [1, 3, 4])
@pytest.mark.parametrize("images", [True, False])
def test_check_env_passes(stage, images):
    env = gymnasium.make(f"marta/Stage{stage}-v0", images=images, render_mode="rgb_array")
    env = env.unwrapped
    check_env(env, skip_render_check=False)
    assert set(env.observation_space.spaces) == (
        {"rgb", "depth", "salience", "state"} if images else {"salience", "state"}
    )
    assert env.action_space.n == {1: 10, 3: 17, 4: 19}[stage]
    assert env.observation_space["state"].n == (1 << 18 if stage == 4 else 1 << 16)


def test_the_stages_are_registered():
    for stage in (1, 2, 3, 4):
        env = gymnasium.make(f"marta/Stage{stage}-v0")
        obs, info = env.reset(seed=3)
        assert env.unwrapped.stage == stage and info["step"] == 0 and info["episode"] == 1
        assert env.render() is None
        env.close()
    env = gymnasium.make("marta/Stage1-v0", render_mode="rgb_array", images=False)
    env.reset(seed=0)
    image = env.render()
    assert image.dtype == np.uint8 and image.shape == (64, 64, 3) and image.any()


def test_observations_are_bounded_and_the_info_is_complete():
    env = marta.Env(1, far=12.5)
    obs, info = env.reset(seed=2)
    assert obs["rgb"].dtype == np.uint8 and obs["rgb"].shape == (64, 64, 3)
    assert obs["depth"].dtype == np.float32 and np.isfinite(obs["depth"]).all()
    assert obs["depth"].max() <= 12.5 and (obs["depth"] == 12.5).any()  # the sky
    assert obs["salience"].shape == (16, 16) and 0 <= obs["state"] < 65536
    for key in ("reward_terms", "winner", "end", "on_target", "in_view", "yaw", "pitch",
                "fovea", "emphasis", "goal", "limit"):
        assert key in info
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(5)  # the fovea to the top left
    assert info["fovea"] == "top-left" and info["step"] == 1
    assert reward == sum(info["reward_terms"].values())


def trajectory(seed, steps=60):
    env = marta.Env(3, images=False)
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(0)
    out = [obs["salience"].copy()]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(int(rng.integers(17)))
        out.append((obs["salience"].copy(), reward, terminated, truncated, info["yaw"]))
        if terminated or truncated:
            obs, _ = env.reset()
    return out


def same(a, b):
    if isinstance(a, tuple):
        return all(same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return a.tobytes() == b.tobytes()
    return a == b


def test_the_same_seed_gives_the_same_trajectory():
    a, b, c = trajectory(4), trajectory(4), trajectory(5)
    assert all(same(x, y) for x, y in zip(a, b, strict=True))
    assert not all(same(x, y) for x, y in zip(a, c, strict=True))


def f32(x):
    return np.float32(x)


def python_run(stage, episodes, seed):
    """The rows of `metrics.csv` made by a Python loop of Env and Agent."""
    env = gymnasium.make(f"marta/Stage{stage}-v0", images=False)
    agent = marta.Agent(stage, seed=seed, episodes=episodes)
    rows = []
    obs, info = env.reset(seed=seed)
    for episode in range(1, episodes + 1):
        if episode > 1:
            obs, info = env.reset()
        steps, new_rows, reward = 0, 0, f32(0)
        choices = {"explore": 0, "exploit": 0, "curious": 0}
        # metrics.csv's reward columns: r_<term>, the actuator's split into motor and
        # virtual by the action it credits.
        terms = {"motor": f32(0), "virtual": f32(0)}
        last = None
        actions = [0] * 19
        while True:
            action = agent.act(obs, info)
            r = agent.last["reward_terms"]
            step_sum = f32(0)
            for v in r.values():  # every term, in its order
                step_sum = f32(step_sum + f32(v))
            reward = f32(reward + step_sum)
            new_rows += agent.last["new_row"]
            for k, v in r.items():
                if k == "actuator":
                    k = "virtual" if last is not None and 6 <= last + 1 <= 10 else "motor"
                terms[k] = f32(terms.get(k, f32(0)) + f32(v))
            if action is None:
                break
            choices[agent.last["choice"]] += 1
            actions[action] += 1
            steps += 1
            last = action
            obs, _, terminated, truncated, info = env.step(action)
            assert terminated == (info["end"] not in (None, "max-steps"))
            assert truncated == (info["end"] == "max-steps")
        on_limit = info["end"] == "joint-limit"
        rows.append({
            "episode": episode, "steps": steps, "reward": reward, "new_rows": new_rows,
            "epsilon": f"{agent.last['epsilon']:.4f}", "end": info["end"],
            "rows_total": len(agent.memory()[0]),
            **{k: f"{v / max(steps, 1):.4f}" for k, v in choices.items()},
            **{f"r_{k}": v for k, v in terms.items()},
            "limit": info["limit"] if on_limit else None,
            "last_action": last + 1 if on_limit else None,
            "emphasis": (info["emphasis"] or "none") if on_limit else None,
            # 17 counts unless stage 4's actions were taken.
            "actions": "/".join(map(str, actions if any(actions[17:]) else actions[:17])),
        })
    return rows, agent


@pytest.mark.parametrize("stage", [1, 3, 4])
def test_env_and_agent_in_python_reproduce_marta_train(tmp_path, stage):
    episodes, seed = 5, 1
    run = marta.train(ROOT / "configs" / f"stage{stage}.toml", tmp_path / "cli",
                      episodes=episodes, seed=seed, set=['record.episodes="none"'])
    rows, agent = python_run(stage, episodes, seed)
    cli = pd.read_csv(tmp_path / "cli" / "metrics.csv", dtype=str, keep_default_na=False)
    assert len(cli) == episodes
    for row, (_, want) in zip(rows, cli.iterrows(), strict=True):
        for key, value in row.items():
            if key not in want:  # a later stage's term: no column, never paid here
                assert key == "r_reacquire" and stage < 4 and value == 0, (key, value)
                continue
            got = want[key]
            if isinstance(value, np.float32):
                assert f32(float(got)) == value, (row["episode"], key, got, value)
            elif value is None:
                assert got == "", (row["episode"], key, got)
            else:
                assert got == str(value), (row["episode"], key, got, value)
    agent.save(tmp_path / "py.qmem")
    assert (tmp_path / "py.qmem").read_bytes() == \
        (tmp_path / "cli" / f"stage{stage}.qmem").read_bytes()
    assert len(run.metrics) == episodes


def test_an_agent_starts_from_a_memory_and_tests_it(tmp_path):
    marta.train(ROOT / "configs" / "stage1.toml", tmp_path / "run", episodes=2,
                set=['record.episodes="none"', "cognition.max_steps=40"])
    memory = tmp_path / "run" / "stage1.qmem"
    agent = marta.Agent(3, memory, mode="test")
    states, q = agent.memory()
    loaded_states, loaded_q = marta._core.load_memory(str(memory), 1)
    assert (states == loaded_states).all() and q.shape == (len(states), 17)
    assert (q[:, :10] == loaded_q).all() and (q[:, 10:] == 0).all()
    env = marta.Env(3, images=False)
    obs, info = env.reset(seed=9)
    while (action := agent.act(obs, info)) is not None:
        assert agent.last["choice"] == "exploit"
        obs, *_, info = env.step(action)
    assert (agent.memory()[0] == states).all()  # frozen: no new rows in test mode


def test_an_empty_memory_in_test_mode_moves_at_random_and_stores_nothing():
    # The bug of the earlier rule: an unseen state acted on a row of zeros, so an empty
    # memory took action 0 (stay) on every step and never moved.
    def episode(seed):
        agent = marta.Agent(1, mode="test", seed=seed)
        env = marta.Env(1, images=False)
        obs, info = env.reset(seed=seed)
        actions = []
        while (action := agent.act(obs, info)) is not None:
            assert agent.last["new_row"] and agent.last["choice"] == "exploit"
            actions.append(int(action))
            obs, *_, info = env.step(action)
        assert len(agent.memory()[0]) == 0  # nothing stored
        return actions

    first = episode(5)
    assert len(set(first)) > 2 and sum(a != 0 for a in first) > len(first) // 2, first
    assert episode(5) == first  # the fresh rows come from the run's seed
    assert episode(6) != first


def test_bad_arguments_are_clear_exceptions(tmp_path):
    with pytest.raises(ValueError, match="stage 5"):
        marta.Env(5)
    with pytest.raises(TypeError, match="stage must be"):
        marta.Env(True)
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        marta.Env(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("stage = 1\n[cognition]\nalpha = 7\n")
    with pytest.raises(ValueError, match="bad.toml.*alpha"):
        marta.Env(bad)
    with pytest.raises(ValueError, match="colour"):
        marta.Env(1, set=["camera.colour=1"])
    with pytest.raises(ValueError, match="render_mode"):
        marta.Env(1, render_mode="human")
    env = marta.Env(1, images=False)
    with pytest.raises(ValueError, match="before reset"):
        env.step(0)
    env.reset(seed=1)
    with pytest.raises(ValueError, match="action 10 is out of range"):
        env.step(10)
    with pytest.raises(ValueError, match="action -1 is out of range"):
        env.step(-1)
    with pytest.raises(TypeError, match="integer"):
        env.step(1.5)
    with pytest.raises(TypeError, match="integer"):
        env.step("1")
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"level": 2})
    with pytest.raises(ValueError, match="count from 1"):
        env.reset(options={"episode": 0})
    env.step(np.int64(0))  # numpy integers are actions
    agent = marta.Agent(1)
    obs, info = env.reset()
    with pytest.raises(TypeError):
        agent.act({"salience": obs["salience"].astype(np.float64)}, info)
    with pytest.raises(TypeError):
        agent.act({"salience": np.zeros(256, np.float32)}, info)
    with pytest.raises(ValueError, match="16, 16"):
        agent.act({"salience": np.zeros((8, 32), np.float32)}, info)
    with pytest.raises(ValueError, match="reward term `tip`"):
        agent.act(obs, {**info, "reward_terms": {"tip": 1.0}})
    with pytest.raises(ValueError, match="episode end named `tired`"):
        agent.act(obs, {**info, "end": "tired"})
    with pytest.raises(ValueError, match="mode `greedy`"):
        marta.Agent(1, mode="greedy")
    with pytest.raises(FileNotFoundError, match="gone.qmem"):
        marta.Agent(1, tmp_path / "gone.qmem")
    corrupt = tmp_path / "corrupt.qmem"
    corrupt.write_bytes(b"MARTAQM\x00" + b"\xff" * 40)
    with pytest.raises(ValueError, match="corrupt.qmem"):
        marta.Agent(1, corrupt)
    assert env.step(0)[4]["step"] == 1  # the env still works after every refusal
