"""Type stubs of the ``marta`` extension module (Rust core, built with maturin)."""

from typing import Optional, Tuple, TypedDict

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
    goal_color: Tuple[float, float, float] = (125.0, 14.0, 11.0),
    goal_distance: float = 1.5,
    goal_region: str = "centre",
) -> AttentionResult:
    """One CONAIM attention step (see docs/design.md) on numpy arrays.

    `emphasis` is None, "color", "distance" or "region"; H and W must be multiples of 16.
    """
