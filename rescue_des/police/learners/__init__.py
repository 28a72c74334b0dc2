"""Coefficient sets and learning rules, one readable file each; ``police.registry`` picks one."""

from __future__ import annotations

from rescue_des.police.learners.fixed import FixedCoefficients, expert, fixed, uniform
from rescue_des.police.registry import make_learner

__all__ = ["FixedCoefficients", "expert", "fixed", "make_learner", "uniform"]
