"""Deprecated: the paper's simulation study moved to :mod:`empc_core.experiments.simulation`
("study" alone is the user study, :mod:`empc_core.study`).

``from empc_core.experiments.study import run_study, StudyConfig, PAPER_STUDY, …`` keeps working
and warns (a :class:`FutureWarning`). The former names are the new ones: ``StudyConfig`` is
:class:`~empc_core.experiments.simulation.SimulationConfig`, ``load_study_config``
``load_simulation_config``, ``study_jobs`` ``simulation_jobs``, ``run_study`` ``run_simulation``,
``PAPER_STUDY`` ``PAPER_SIMULATION``; ``Job``, ``job_label`` and ``run_jobs`` keep their names.
"""

from __future__ import annotations

from ..deprecation import warn_moved
from .simulation import (  # noqa: F401 (the former module's classes, importable from it as before)
    PAPER_SIMULATION,
    Appendix,
    Cell,
    Fig3b,
    Grid,
    ImpactSweep,
    Job,
    LambdaSweep,
    Method,
    PaperCell,
    Tune,
    SimulationConfig,
    job_label,
    load_simulation_config,
    run_jobs,
    run_simulation,
    simulation_jobs,
)

__all__ = ["StudyConfig", "Method", "Grid", "Job", "study_jobs", "job_label", "run_jobs", "run_study", "load_study_config", "PAPER_STUDY"]

StudyConfig = SimulationConfig
load_study_config = load_simulation_config
study_jobs = simulation_jobs
run_study = run_simulation
PAPER_STUDY = PAPER_SIMULATION

warn_moved("empc_core.experiments.study", "empc_core.experiments.simulation",
           "StudyConfig, load_study_config, study_jobs, run_study and PAPER_STUDY are SimulationConfig, "
           "load_simulation_config, simulation_jobs, run_simulation and PAPER_SIMULATION there")
