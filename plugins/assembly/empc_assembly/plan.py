"""The assembly's task plan: per part pick → align → insert → (fasten) → verify.

A round takes every part once, in an order drawn per run; the ``T`` steps run through as many
rounds as they need (a new round re-assembles from scratch) and the last round is truncated.
"""

from __future__ import annotations

import numpy as np

from empc_core.domain import SkillLibrary, TaskPlan, TaskStep

from .scene import Part

__all__ = ["part_sequence", "assembly_plan"]


def part_sequence(part: Part) -> list[str]:
    """The skills that assemble ``part``."""
    return ["pick", "align", "insert"] + (["fasten"] if part.kind.needs_fasten else []) + ["verify"]


def assembly_plan(parts: tuple[Part, ...], steps: int, skills: SkillLibrary, rng: np.random.Generator) -> TaskPlan:
    """``steps`` steps; ``TaskStep.info``: ``part``, ``kind``, ``hole``, ``round`` (0-based) and
    ``key`` (``"round:part"``, the state's key)."""
    out: list[TaskStep] = []
    round_ = 0
    while len(out) < steps:
        for i in rng.permutation(len(parts)):
            part = parts[int(i)]
            for skill in part_sequence(part):
                if len(out) == steps:
                    break
                out.append(TaskStep(len(out) + 1, skill, part.name,
                                    {"part": part.name, "kind": part.kind_name, "hole": part.hole,
                                     "round": round_, "key": f"{round_}:{part.name}"}))
        round_ += 1
    return TaskPlan(out, skills)
