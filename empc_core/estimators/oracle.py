"""Deprecated: the ``oracle`` estimator is :mod:`empc_core.estimators.true_state` (``true_state``)."""

from .true_state import OracleEstimator, oracle_estimator

__all__ = ["OracleEstimator", "oracle_estimator"]
