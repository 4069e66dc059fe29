"""Engagement estimators, a registered kind (``estimator:`` in a run config): ``open_loop`` (the
paper's, the default), ``particle`` (a particle filter on the person's signals) and
``true_state`` (the simulated user's true state)."""

from .base import AnswerSignal, Estimate, Estimator, EstimatorBase, EstimatorContext, PlanningModel
from .open_loop import OpenLoopEstimator, open_loop_estimator
from .particle import ParticleEstimator, ParticleOptions, particle_estimator
from .profile import read_profile, write_profile
from .true_state import TrueStateEstimator, true_state_estimator

__all__ = ["AnswerSignal", "Estimate", "Estimator", "EstimatorBase", "EstimatorContext", "PlanningModel",
           "OpenLoopEstimator", "open_loop_estimator", "TrueStateEstimator", "true_state_estimator",
           "ParticleEstimator", "ParticleOptions", "particle_estimator", "read_profile", "write_profile"]
