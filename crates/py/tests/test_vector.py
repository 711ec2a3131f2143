"""`marta.VectorEnv`: Gymnasium's vector API on N worlds stepped together, world i
exactly `marta.Env` with seed s + i, autoreset on the next step, deterministic."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import marta

SHORT = ["cognition.max_steps=15"]  # episodes end often, so autoreset is exercised


def rollout(env, seed, steps=60):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(7)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(
            rng.integers(env.single_action_space.n, size=env.num_envs))
        out.append((obs, reward, terminated, truncated))
    return out


def equal(a, b):
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple):
        return all(equal(x, y) for x, y in zip(a, b, strict=True))
    return np.array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.parametrize("stage", [1, 3, 4])
def test_each_world_is_the_single_env_with_its_seed(stage):
    n = 3
    vec = marta.VectorEnv(stage, n, images=stage == 1, set=SHORT)
    sync = SyncVectorEnv([lambda: marta.Env(stage, images=stage == 1, set=SHORT)] * n,
                         autoreset_mode=AutoresetMode.NEXT_STEP)
    assert vec.observation_space == sync.observation_space
    assert vec.action_space == sync.action_space
    ours, theirs = rollout(vec, 11), rollout(sync, 11)
    assert all(equal(a, b) for a, b in zip(ours, theirs, strict=True))
    ends = sum(int(t.sum() + u.sum()) for _, _, t, u in ours[1:])
    assert ends >= n  # every world went through at least one autoreset


def test_make_vec_with_the_vector_entry_point():
    env = gymnasium.make_vec("marta/Stage1-v0", num_envs=4,
                             vectorization_mode="vector_entry_point", images=False)
    assert isinstance(env.unwrapped, marta.VectorEnv)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, infos = env.reset(seed=0)
    assert obs["salience"].shape == (4, 16, 16) and obs["state"].shape == (4,)
    assert env.observation_space.contains(obs)
    obs, rewards, terminated, truncated, infos = env.step(env.action_space.sample())
    assert rewards.shape == (4,) and rewards.dtype == np.float32
    assert terminated.dtype == bool and list(infos["step"]) == [1, 1, 1, 1]
    env.close()


def test_autoreset_and_seeding_are_deterministic():
    a = rollout(marta.VectorEnv(1, 4, set=SHORT), 5)
    b = rollout(marta.VectorEnv(1, 4, set=SHORT), 5)
    c = rollout(marta.VectorEnv(1, 4, set=SHORT), 6)
    assert all(equal(x, y) for x, y in zip(a, b, strict=True))
    assert not all(equal(x, y) for x, y in zip(a, c, strict=True))
    # The step after an end is a reset: step 0 of the world's next episode, reward 0.
    env = marta.VectorEnv(1, 2, images=False, set=SHORT)
    env.reset(seed=1)
    for _ in range(40):
        _, _, terminated, truncated, _ = env.step(np.zeros(2, np.int64))
        if (terminated | truncated).any():
            break
    ended = terminated | truncated
    _, rewards, terminated, truncated, infos = env.step(np.zeros(2, np.int64))
    assert (infos["step"][ended] == 0).all() and (infos["episode"][ended] == 2).all()
    assert (rewards[ended] == 0).all() and not (terminated | truncated)[ended].any()


def test_bad_actions_are_clear_exceptions():
    env = marta.VectorEnv(1, 2, images=False)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(np.zeros(3, np.int64))
    with pytest.raises(TypeError, match="integers"):
        env.step(np.zeros(2, np.float32))
    with pytest.raises(ValueError, match="world 1: action 10 is out of range"):
        env.step(np.array([0, 10]))
    with pytest.raises(ValueError, match="num_envs = 0"):
        marta.VectorEnv(1, 0)
    with pytest.raises(ValueError, match="stage 7"):
        marta.VectorEnv(7, 2)
    env.step(np.array([1, 2]))  # still usable
