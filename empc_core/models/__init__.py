"""Engagement dynamics and workload: pure, vectorisable models of the user's state."""

from .engagement import EngagementParams, EngagementState, OpenLoopEngagement, engagement_step
from .workload import WorkloadModel, WorkloadTracker

__all__ = [
    "EngagementParams",
    "EngagementState",
    "OpenLoopEngagement",
    "engagement_step",
    "WorkloadModel",
    "WorkloadTracker",
]
