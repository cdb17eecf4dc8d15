"""Planners: plain Python over a :class:`~ppp_jax.backends.Backend` (they never import jax)."""

from .options import PlannerOptions
from .result import PlanResult, Segment
from .run import PLANNERS, plan_problem

__all__ = ["PLANNERS", "PlanResult", "PlannerOptions", "Segment", "plan_problem"]
