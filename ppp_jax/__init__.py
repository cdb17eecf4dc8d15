"""ppp_jax: the Practical Pushing Planner with JAX-batched kernels (public API)."""

from .errors import InputError
from .simulate import Replay, replay
from .world import DIRECTIONS, Config, Movable, Problem, Shape

__all__ = ["DIRECTIONS", "Config", "InputError", "Movable", "Problem", "Replay", "Shape", "replay"]
__version__ = "0.1.0"
