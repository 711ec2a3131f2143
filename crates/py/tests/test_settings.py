"""Every setting from Python: `set=` takes what `--set` takes, as a dict or as
`"key=value"` strings; `learner=` and `profile=` where they apply; a bad key raises
ValueError naming it; `marta.__version__` is set."""

import tomllib
from pathlib import Path

import pytest

import marta

ROOT = Path(__file__).resolve().parents[3]


def test_the_version_is_set():
    assert marta.__version__ == marta.version() and marta.__version__.count(".") == 2


def test_an_agent_takes_a_dict_of_settings_and_trains_the_network_learner():
    agent = marta.Agent(3, seed=1, episodes=2, set={"cognition.learner": "network",
                                                     "cognition.max_steps": 20})
    assert agent.core.learner == "network"
    env = marta.Env(3, images=False, set={"cognition.max_steps": 20})
    obs, info = env.reset(seed=1)
    for episode in (1, 2):
        if episode > 1:
            obs, info = env.reset()
        steps = 0
        while (action := agent.act(obs, info)) is not None:
            obs, _, _, _, info = env.step(action)
            steps += 1
        assert steps <= 20
    assert marta.Agent(3, set=["cognition.learner=network"]).core.learner == "network"


def test_a_bad_key_or_value_raises_value_error_naming_it():
    with pytest.raises(ValueError, match="cognition.learnr"):
        marta.Agent(3, set={"cognition.learnr": "network"})
    with pytest.raises(ValueError, match="cognition.learner"):
        marta.Agent(3, set={"cognition.learner": "forest"})
    with pytest.raises(ValueError, match="camera.widht"):
        marta.Env(1, set={"camera.widht": 64})
    with pytest.raises(TypeError, match="cognition.alpha"):
        marta.Agent(3, set={"cognition.alpha": object()})
    with pytest.raises(ValueError, match="nonesuch"):
        marta.Env(1, profile="nonesuch")


def test_train_takes_a_profile_a_learner_and_a_dict(tmp_path):
    run = marta.train(ROOT / "configs" / "stage3.toml", tmp_path / "run", episodes=1,
                      profile="authors-mechanics", learner="table",
                      set={"record.episodes": "none", "cognition.max_steps": 30,
                           "stage3.camera.fov_deg": 50.0})
    cfg = tomllib.loads((tmp_path / "run" / "config.toml").read_text())
    assert cfg["cognition"]["limits"] == "clamp"
    assert cfg["cognition"]["step_reward"] == 1.0
    assert cfg["cognition"]["max_steps"] == 30
    assert cfg["camera"]["fov_deg"] == 50.0
    assert cfg["cognition"]["learner"] == "table"
    assert run is not None
