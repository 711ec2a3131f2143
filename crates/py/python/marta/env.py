"""Marta's world as a Gymnasium environment, and the paper's learner to run against it.

``marta.Env`` runs the same Rust simulator, attention and task as the actors, in
process. Its reward is the world's part of the paper's reward: the ``actuator``,
``top_down``, ``penalty`` and ``bonus`` terms. The learner's own terms (``new_row``, +1
for a new procedural-memory row, and ``curiosity``) depend on its memory, so
``marta.Agent`` adds them itself.
"""

from __future__ import annotations

import operator
from os import PathLike
from typing import Any

import numpy as np

from . import _core

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError:  # pragma: no cover - the `gym` extra is missing
    gym = None


def _need_gym():
    if gym is None:
        raise ImportError(
            "marta.Env needs gymnasium: pip install 'marta[gym]' (or pip install gymnasium)"
        )


_Base = gym.Env if gym is not None else object


def _observation_space(core, images: bool):
    """One world's observation space, from a core Env's shape and bounds."""
    h, w = core.shape
    obs: dict[str, Any] = {}
    if images:
        obs["rgb"] = spaces.Box(0, 255, (h, w, 3), np.uint8)
        obs["depth"] = spaces.Box(0.0, core.far, (h, w), np.float32)
    obs["salience"] = spaces.Box(0.0, core.salience_max, (16, 16), np.float32)
    # Stage 4 (ours) adds the trace's two bits above the view's 16.
    obs["state"] = spaces.Discrete(1 << (18 if core.stage >= 4 else 16))
    return spaces.Dict(obs)


class Env(_Base):
    """Marta in her world, one stage: ``Env(1)``, ``Env(3)`` or ``Env("my_stage.toml")``.

    Observation (a ``Dict``): ``rgb`` uint8 (H, W, 3) and ``depth`` float32 (H, W),
    metres, with "nothing hit" (``inf``) given as ``far`` (the camera's far plane by
    default), unless ``images=False``; ``salience`` float32 (16, 16), the salience map
    L = M ⊙ C, within [0, m_max]; ``state``, the 16-bit state read off L (in stage 4,
    ours, with the trace's two bits above them).

    Action: ``Discrete(10)`` in stages 1 and 2, ``Discrete(17)`` in stage 3,
    ``Discrete(19)`` in stage 4 (17 and 18 act on the trace); action
    ``k`` is the paper's action id ``k + 1`` (0 stays, 1/2 turn the neck, 3/4 tilt the
    head, 5–9 move the fovea, 10–13 move the head relative to the fovea's region, 14–16
    emphasise colour, distance or region).

    ``reset(seed=s)`` begins episode 1 of the run with seed ``s``; ``reset()`` begins
    the next episode of the same run, so episode ``e`` is ``marta train``'s episode
    ``e`` (``options={"episode": e}`` jumps to it). An episode is terminated by a fall,
    a joint limit or too long without salience, and truncated after ``max_steps``
    (500). ``info`` has the step, the world's ``reward_terms``, the ``winner`` cell (-1 for none),
    the ``end``, the ground truth (``on_target``, ``in_view``), the head's ``yaw`` and
    ``pitch``, the ``fovea``, the ``emphasis``, volition's ``goal`` and the ``limit``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        config_or_stage: int | str | PathLike = 1,
        *,
        seed: int | None = None,
        render_mode: str | None = None,
        images: bool = True,
        far: float | None = None,
        set: list[str] | dict | None = None,
        profile: str | None = None,
    ):
        _need_gym()
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: use 'rgb_array' or None")
        if not isinstance(images, bool):
            raise TypeError("images must be True or False")
        self.core = _core.StageWorld(config_or_stage, seed=seed, set=set, far=far, images=images,
                                     profile=profile)
        self.render_mode = render_mode
        self.images = images
        self.observation_space = _observation_space(self.core, images)
        self.action_space = spaces.Discrete(self.core.actions)

    @property
    def stage(self) -> int:
        """The stage, 1–3."""
        return self.core.stage

    @property
    def max_steps(self) -> int:
        """Steps after which an episode is truncated."""
        return self.core.max_steps

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        episode = options.pop("episode", None)
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}: only 'episode'")
        if episode is not None:
            episode = operator.index(episode)
            if episode < 1:
                raise ValueError(f"episode {episode}: episodes count from 1")
        return self.core.reset(seed=seed, episode=episode)

    def step(self, action):
        try:
            action = operator.index(action)
        except TypeError:
            raise TypeError(
                f"the action must be an integer in 0..{self.core.actions - 1}, "
                f"not {type(action).__name__}"
            ) from None
        return self.core.step(action)

    def render(self):
        """The camera image, uint8 (H, W, 3) (with ``render_mode="rgb_array"``)."""
        if self.render_mode == "rgb_array":
            return self.core.render()
        return None


_VectorBase = gym.vector.VectorEnv if gym is not None else object


class VectorEnv(_VectorBase):
    """``num_envs`` independent worlds of one stage, stepped together (in parallel over
    the cores, the GIL released), with Gymnasium's vector API: observations stacked
    per key (``rgb`` (N, H, W, 3), ``depth`` (N, H, W), ``salience`` (N, 16, 16),
    ``state`` (N,)), rewards, terminations and truncations as (N,) arrays, and
    autoreset on the next step (the step after world i's episode ends resets it and
    ignores its action). ``reset(seed=s)`` begins episode 1 of the run with seed
    ``s + i`` in world i; each autoreset begins that world's next episode. World i is
    then exactly ``marta.Env`` with seed ``s + i``.

    ``infos`` holds (N,) arrays of ``episode``, ``step``, the world's terms
    (``actuator``, ``top_down``, ``penalty``, ``bonus``), ``winner`` (-1 for none),
    ``on_target`` and ``in_view``, and ``end``, a list of each world's end (None while
    it runs).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(
        self,
        config_or_stage: int | str | PathLike = 1,
        num_envs: int = 1,
        *,
        seed: int | None = None,
        render_mode: str | None = None,
        images: bool = True,
        far: float | None = None,
        set: list[str] | dict | None = None,
        profile: str | None = None,
    ):
        _need_gym()
        from gymnasium.vector import AutoresetMode
        from gymnasium.vector.utils import batch_space

        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode {render_mode!r}: use 'rgb_array' or None")
        if not isinstance(num_envs, int) or isinstance(num_envs, bool):
            raise TypeError("num_envs must be an integer")
        self.metadata = {**self.metadata, "autoreset_mode": AutoresetMode.NEXT_STEP}
        self.core = _core.StageWorlds(config_or_stage, num_envs, set=set, far=far, images=images,
                                      profile=profile)
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.single_observation_space = _observation_space(self.core, images)
        self.single_action_space = spaces.Discrete(self.core.actions)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self._seed = seed

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if options:
            raise ValueError(f"unknown reset options {sorted(options)}")
        if seed is None and self._seed is not None:
            seed, self._seed = self._seed, None
        if seed is not None:
            seed = operator.index(seed)
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
        return self.core.reset(seed=seed)

    def step(self, actions):
        actions = np.asarray(actions)
        if not np.issubdtype(actions.dtype, np.integer):
            raise TypeError(f"actions must be integers, not {actions.dtype}")
        if actions.shape != (self.num_envs,):
            raise ValueError(f"actions must have shape ({self.num_envs},), not {actions.shape}")
        return self.core.step(np.ascontiguousarray(actions, dtype=np.int64))

    def render(self):
        """Every world's camera image, uint8 (N, H, W, 3) (with ``render_mode="rgb_array"``)."""
        if self.render_mode == "rgb_array":
            return self.core.render()
        return None


class Agent:
    """The paper's learner: state, recall, the ε-greedy decision with curiosity and
    Q-learning, on the same stage settings as ``Env`` (``Agent(1)``,
    ``Agent("my_stage.toml")``). ``memory`` is a memory file to start from (a table or
    a network); ``mode`` is ``"train"``, ``"test"`` (greedy, frozen) or ``"random"``;
    ``learner`` is ``"table"`` (the paper's Q-table, the default) or ``"network"`` (a
    DQN over the salience map). Its seed and episode count (which sets the ε schedule)
    default to the stage file's.

    With the same seed, this loop is ``marta train``::

        obs, info = env.reset(seed=1)
        for episode in range(1, episodes + 1):
            if episode > 1:
                obs, info = env.reset()
            while (action := agent.act(obs, info)) is not None:
                obs, reward, terminated, truncated, info = env.step(action)
    """

    def __init__(
        self,
        config_or_stage: int | str | PathLike = 1,
        memory: str | PathLike | None = None,
        *,
        seed: int | None = None,
        episodes: int | None = None,
        mode: str = "train",
        set: list[str] | dict | None = None,
        learner: str | None = None,
        profile: str | None = None,
    ):
        self.core = _core.Learner(
            config_or_stage,
            memory=memory,
            seed=seed,
            episodes=episodes,
            mode=mode,
            set=set,
            learner=learner,
            profile=profile,
        )
        self.last: dict | None = None

    @property
    def actions(self) -> int:
        """Actions in this stage."""
        return self.core.actions

    def begin_episode(self, episode: int) -> None:
        """Starts ``episode`` (1-based) with its seed (``act`` does it at step 0)."""
        self.core.begin_episode(episode)

    def act(self, obs: dict, info: dict) -> int | None:
        """Credits the last action with ``info``'s reward terms (and learns), then
        chooses the next action; ``None`` once ``info["end"]`` says the episode ended.
        ``self.last`` keeps what the step did (state, reward terms, Q-row, choice)."""
        if info["step"] == 0:
            self.core.begin_episode(info["episode"])
        self.last = self.core.step(
            obs["salience"], info["reward_terms"], info["end"], info.get("emphasis"),
            int(obs.get("state", 0)) & ~0xFFFF,
        )
        return self.last["action"]

    @property
    def learner(self) -> str:
        """``"table"`` or ``"network"``."""
        return self.core.learner

    def q_values(self, salience: np.ndarray, emphasis: str | None = None) -> np.ndarray:
        """The memory's Q-values for salience maps, float32 ``(actions,)`` for one
        ``(16, 16)`` map or ``(n, actions)`` for ``(n, 16, 16)``: a network's output, or
        the table's row of each map's state (zeros for a state it never saw).
        ``emphasis`` (``"color"``, ``"distance"``, ``"region"``) is the one in force."""
        maps = np.ascontiguousarray(salience, dtype=np.float32)
        if maps.ndim == 2:
            return np.asarray(self.core.q_values(maps, emphasis), dtype=np.float32)
        return np.stack([self.q_values(m, emphasis) for m in maps])

    def memory(self) -> tuple[np.ndarray, np.ndarray]:
        """The procedural memory: ``(states uint16[n], q float32[n, actions])``."""
        return self.core.memory()

    def save(self, path: str | PathLike) -> None:
        """Saves the procedural memory to ``path`` (a ``.qmem`` file)."""
        self.core.save(path)


def register() -> None:
    """Registers ``marta/Stage1-v0`` to ``marta/Stage3-v0``, and ``marta/Stage4-v0``
    (ours, beyond the paper)."""
    if gym is None:
        return
    for stage in (1, 2, 3, 4):
        env_id = f"marta/Stage{stage}-v0"
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="marta.env:Env",
                         vector_entry_point="marta.env:VectorEnv",
                         kwargs={"config_or_stage": stage})
