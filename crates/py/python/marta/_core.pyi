"""Type stubs of the native module ``marta._core`` (Rust, built with maturin)."""

import os
from typing import Any, Mapping, Optional, Sequence, Tuple, TypedDict

import numpy as np
import numpy.typing as npt

class RenderResult(TypedDict):
    rgb: npt.NDArray[np.uint8]  # (H, W, 3)
    depth: npt.NDArray[np.float32]  # (H, W), metres along the optical axis, inf = no hit
    ids: npt.NDArray[np.uint16]  # (H, W), object ids
    backend: str  # "gl" or "vulkan"

class AttentionResult(TypedDict):
    bottom_up: npt.NDArray[np.float32]  # (4, 16, 16): F_R, F_G, F_B, F_D
    top_down: npt.NDArray[np.float32]  # (16, 16), zeros without emphasis
    combined: npt.NDArray[np.float32]  # (16, 16), C
    attentional: npt.NDArray[np.float32]  # (16, 16), M in [0, 2]
    salience: npt.NDArray[np.float32]  # (16, 16), L = M * C
    winner: Optional[int]  # cell index row * 16 + col, None for no salience
    winner_top_down: bool
    winner_moving: bool  # its block moved while the head stood still

class Control(TypedDict, total=False):
    emphasis: Optional[str]  # None, "color", "distance" or "region"
    goal_color: Tuple[float, float, float]  # RGB 0-255
    goal_distance: float  # metres
    goal_region: str  # "top-left", "top-right", "bottom-left", "bottom-right", "centre"

class WorldTerms(TypedDict):
    """The world's reward terms (``info["reward_terms"]``), named as in Rust's ``Term``."""

    # generated from the term table (crates/vocab/tests/generated.rs): begin
    actuator: float  # +1: the actuator was held on or directed to the attention winner.
    top_down: float  # +1 (stage 3): the winner's cell holds the emphasised goal (by the reading).
    penalty: float  # −10: a fall, a joint limit, too long without salience (or, if set, the step limit).
    bonus: float  # The authors' fixed rewards, 0 by default: every step, each attentional action.
    reacquire: float  # +1 (stage 4, ours): the Pioneer, out from behind a screen, is in the gaze cone within the window.
    # generated from the term table: end

class RewardTerms(WorldTerms):
    """Every term of the reward (``agent.last["reward_terms"]``): the world's and the
    learner's own."""

    # generated from the term table (crates/vocab/tests/generated.rs): begin
    new_row: float  # +1: this step created a new procedural-memory row.
    curiosity: float  # +c (`curiosity_mode = reward`): the action was untried when chosen.
    # generated from the term table: end

class Attention:
    """The attentional system with its state: inhibition of return and motion
    detection carry over from step to step, as in the attention actor."""

    def __init__(self, config: Optional[str] = None) -> None:
        """The system of a stage file's ``[attention]`` section, or the defaults.

        Raises FileNotFoundError for a missing file and ValueError for a bad one.
        """
    def step(
        self,
        rgb: npt.NDArray[np.uint8],
        depth: npt.NDArray[np.float32],
        control: Optional[Control] = None,
        head: Optional[Tuple[float, float]] = None,
    ) -> AttentionResult:
        """One step on an (H, W, 3) uint8 image and an (H, W) float32 depth map.

        ``control`` holds the top-down goals (none: no emphasis); ``head`` is the
        measured (yaw, pitch) in radians, for motion detection. A wrong dtype is a
        TypeError, a wrong shape a ValueError.
        """
    def reset(self) -> None:
        """Forgets earlier winners and the last frame, as at an episode's start."""

def version() -> str:
    """The marta version."""

def render(config: str, seed: int = 1, steps: int = 0) -> RenderResult:
    """Render Marta's camera view of a stage config after `steps` agent steps.

    Raises ValueError for a bad config file (the message names the file and key).
    """

def attention(
    rgb: npt.NDArray[np.uint8],
    depth: npt.NDArray[np.float32],
    emphasis: Optional[str] = None,
    goal_color: Tuple[float, float, float] = (139.0, 15.0, 12.0),
    goal_distance: float = 1.5,
    goal_region: str = "centre",
) -> AttentionResult:
    """One CONAIM attention step (see docs/design.md) on numpy arrays.

    `emphasis` is None, "color", "distance" or "region"; H and W must be multiples of 16.
    """

def check_metrics(path: str) -> int:
    """Checks a ``metrics.csv`` row by row and returns its number of episodes.

    Raises FileNotFoundError for a missing file and ValueError, naming the file and
    the column, for a bad one.
    """

def load_memory(
    path: str, stage: Optional[int] = None
) -> Tuple[npt.NDArray[np.uint16], npt.NDArray[np.float32]]:
    """A procedural memory (``.qmem``) as ``(states uint16[n], q float32[n, actions])``.

    With ``stage``, a file of another stage is a ValueError.
    """

def read_frames(path: str, channels: Optional[Sequence[str]] = None) -> list[dict[str, Any]]:
    """The steps of a recording (MCAP), each a dict.

    Keys: ``episode``, ``step``, ``action``, ``state``, ``reward``, ``end``, ``winner``
    (cell ``row * 16 + col`` or None), and the recorded images: ``rgb`` (H, W, 3)
    uint8, ``depth`` (H, W) float32, ``ids`` (H, W) uint16, ``salience``,
    ``combined``, ``attentional`` (16, 16) float32. ``channels`` (topics such as
    ``/camera/rgb``) keeps only those images.
    """

def train(
    config: str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    episodes: Optional[int] = None,
    seed: Optional[int] = None,
    transport: str = "inproc",
    set: Optional[Sequence[str] | Mapping[str, Any]] = None,
    profile: Optional[str] = None,
    learner: Optional[str] = None,
    start_from: Optional[str | os.PathLike[str]] = None,
    resume: bool = False,
    force: bool = False,
) -> None:
    """Trains one stage into ``out``, as ``marta train`` does.

    Raises FileNotFoundError for a missing file, ValueError for bad input (naming the
    file and key, or a folder in use or holding a run), KeyboardInterrupt when Ctrl-C
    stopped the run (resumable with ``resume=True``) and RuntimeError otherwise.
    """

def study_table(path: str) -> list[dict[str, Any]]:
    """The study table of a study folder, a dict per variant (see ``marta.load_study``).

    Raises FileNotFoundError for a missing folder and ValueError for one that is not
    a study.
    """

class StageWorld:
    """The simulator, attention and the task of one stage, in process (``marta.Env``
    wraps it as a Gymnasium environment)."""

    stage: int
    actions: int
    shape: Tuple[int, int]  # (H, W)
    far: float
    backend: str
    salience_max: float
    max_steps: int
    seed: int
    episodes: int
    def __init__(
        self,
        stage: int | str | os.PathLike[str],
        *,
        seed: Optional[int] = None,
        set: Optional[Sequence[str] | Mapping[str, Any]] = None,
        far: Optional[float] = None,
        images: bool = True,
        profile: Optional[str] = None,
    ) -> None:
        """A stage number (the built-in configuration) or a stage file, with a
        profile's overrides, then ``set``'s (a dict of dotted keys and values, or
        ``key=value`` strings). Raises ValueError (naming a bad key), TypeError or
        FileNotFoundError."""
    def config_toml(self) -> str:
        """The resolved configuration, as TOML."""
    def reset(
        self, *, seed: Optional[int] = None, episode: Optional[int] = None
    ) -> Tuple[dict[str, Any], dict[str, Any]]:
        """Begins ``episode`` (the next when None; 1 when a seed is given)."""
    def step(
        self, action: int
    ) -> Tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Takes 0-based ``action``: (observation, reward, terminated, truncated, info)."""
    def render(self) -> npt.NDArray[np.uint8]:
        """The camera image, (H, W, 3)."""

class StageWorlds:
    """N independent worlds of one stage stepped together (``marta.VectorEnv`` wraps
    it); world i has the bits of a ``StageWorld`` of its seed."""

    num_envs: int
    stage: int
    actions: int
    shape: Tuple[int, int]  # (H, W)
    far: float
    salience_max: float
    def __init__(
        self,
        stage: int | str | os.PathLike[str],
        num_envs: int,
        *,
        set: Optional[Sequence[str] | Mapping[str, Any]] = None,
        far: Optional[float] = None,
        images: bool = True,
        profile: Optional[str] = None,
    ) -> None:
        """A stage number or a stage file, with a profile's and ``set``'s overrides."""
    def reset(
        self, *, seed: Optional[int] = None
    ) -> Tuple[dict[str, Any], dict[str, Any]]:
        """Begins every world's next episode (with ``seed``, world i begins episode 1
        of the run with seed ``seed + i``): (observations, infos)."""
    def step(
        self, actions: npt.NDArray[np.int64]
    ) -> Tuple[
        dict[str, Any],
        npt.NDArray[np.float32],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
        dict[str, Any],
    ]:
        """One 0-based action per world; a world that ended at the last step is reset
        instead: (observations, rewards, terminations, truncations, infos)."""
    def render(self) -> npt.NDArray[np.uint8]:
        """Every world's camera image, (N, H, W, 3)."""

class Learner:
    """The paper's learner (``marta.Agent`` wraps it)."""

    actions: int
    def __init__(
        self,
        stage: int | str | os.PathLike[str],
        *,
        memory: Optional[str | os.PathLike[str]] = None,
        seed: Optional[int] = None,
        episodes: Optional[int] = None,
        mode: str = "train",
        set: Optional[Sequence[str] | Mapping[str, Any]] = None,
        learner: Optional[str] = None,
        profile: Optional[str] = None,
    ) -> None:
        """A learner on a stage's cognition settings, from scratch or a memory file;
        ``learner`` is ``"table"`` or ``"network"``."""
    learner: str
    def begin_episode(self, episode: int) -> None:
        """Starts ``episode`` (1-based) with its seed."""
    def step(
        self,
        salience: npt.NDArray[np.float32],
        terms: Mapping[str, float],
        end: Optional[str] = None,
        emphasis: Optional[str] = None,
        trace: int = 0,
    ) -> dict[str, Any]:
        """Credits the last action with the world's ``terms`` (keys of ``WorldTerms``),
        learns, and chooses (``action`` None once ``end`` is set); ``emphasis`` is the
        one in force; ``trace`` is stage 4's trace bits (``obs["state"]`` above its 16
        view bits). The dict's ``reward_terms`` is a ``RewardTerms``."""
    def q_values(
        self, salience: npt.NDArray[np.float32], emphasis: Optional[str] = None
    ) -> list[float]:
        """The memory's Q-values for one (16, 16) salience map."""
    def memory(self) -> Tuple[npt.NDArray[np.uint16], npt.NDArray[np.float32]]:
        """The procedural memory: (states, q)."""
    def save(self, path: str | os.PathLike[str]) -> None:
        """Saves the memory (atomically)."""

def curriculum(
    config: str,
    out: Optional[str] = None,
    *,
    episodes: Optional[int] = None,
    seed: Optional[int] = None,
    seeds: int = 1,
    transport: Optional[str] = None,
    set: Optional[Sequence[str] | Mapping[str, Any]] = None,
    profile: Optional[str] = None,
    learner: Optional[str] = None,
    part: str = "all",
    resume: bool = False,
    force: bool = False,
    batch: int = 1,
) -> str:
    """Runs a curriculum as ``marta curriculum`` does (``part``: ``"all"``, or one
    task of it: ``"first"`` (the shared stages), ``"reuse"``, ``"scratch"``; ``batch``: train several
    seeds' runs here, that many worlds together); returns the run folder."""

def study(
    config: str,
    out: Optional[str] = None,
    *,
    seeds: Optional[int] = None,
    episodes: Optional[int] = None,
    scenarios: str = "configs/validate",
    resume: bool = False,
    force: bool = False,
    batch: int = 1,
    profile: Optional[str] = None,
) -> str:
    """Runs a study locally as ``marta study`` does (``batch``: train the curricula
    here, that many worlds together; ``profile``: overrides every variant takes
    first); returns the study folder."""

def validate(
    source: str,
    *,
    experiment: str = "all",
    scenarios: str = "configs/validate",
    episodes: Optional[int] = None,
    force: bool = False,
) -> str:
    """Validates a run folder or memory file; returns the ``validation.md`` written."""

def claims(runs: Sequence[str]) -> list[dict[str, Any]]:
    """The paper's claims on curriculum folders: ``claim``, ``greater``, ``smaller``,
    ``measure``, ``greater_mean``, ``smaller_mean``, ``seeds_agreeing``, ``seeds``,
    ``holds``, ``verdict`` (as ``marta claims`` words it), ``difference``,
    ``difference_low`` and ``difference_high`` (the mean paired difference and its 95%
    bootstrap interval over seeds)."""

def cli(argv: Sequence[str]) -> int:
    """Runs the command line (program name first); returns its exit code."""

def set_marta_command(program: str, args: Sequence[str]) -> None:
    """Sets how child runs and actors start the command line (the first call stays)."""

class StudyPlan:
    """A study held open for an outside scheduler: its folder claimed and locked, its
    runs planned, ``study.md`` written from what was gathered."""

    out: str
    curriculum: str
    episodes: Optional[int]
    transport: str
    validation_episodes: int
    def __init__(
        self,
        config: str,
        out: Optional[str] = None,
        *,
        seeds: Optional[int] = None,
        episodes: Optional[int] = None,
        resume: bool = False,
        force: bool = False,
    ) -> None: ...
    def runs(self) -> list[dict[str, Any]]:
        """One dict per curriculum: ``variant``, ``seed``, ``out``, ``set``, ``validate``."""
    def write(self, seconds: float) -> str:
        """Writes ``study.md`` and ``study.png``; returns the page."""
