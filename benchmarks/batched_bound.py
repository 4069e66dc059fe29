"""How much a particle filter batched over rollouts could save: an upper bound, in one process.

``empc robustness`` runs every rollout's particle filter on its own, arrays of shape (N,). A
batched session would run the filter of ``B`` rollouts at once, arrays of shape (B, N). This
script times one weighing by a likelihood, the operations of
:meth:`empc_core.estimators.particle.ParticleEstimator._weigh` (the NaN guard, the maximum, the
normalisation by the log of the sum of exponentials, the effective sample size's sum of
squares), for ``B`` rollouts one after another and for the ``B`` rows of one array at once, and
checks that every number is the same bit for bit (numpy's pairwise sum along a contiguous row is
the sum of that row alone). It prints, per ``B``, the microseconds of each way and their ratio:
what batching could at most take off the filter's arithmetic (its random draws stay one call per
rollout, each rollout's generator its own). Both ways are timed in the same run, alternating,
fastest of ``--repeat`` each.

Run from the repository root::

    .venv/bin/python benchmarks/batched_bound.py [--particles 1000] [--batch 5 10 30] [--repeat 7]
"""

from __future__ import annotations

import argparse
import timeit

import numpy as np

__all__ = ["weigh", "main"]


def weigh(log_w: np.ndarray, log_lik: np.ndarray, axis: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The weighing's arithmetic on (N,) arrays (``axis=None``) or on the rows of (B, N) arrays
    (``axis=1``): the new log weights and ``Σ w²`` (per row)."""
    keep = axis is not None
    out = log_w + np.where(np.isnan(log_lik), -np.inf, log_lik)
    out -= out.max(axis=axis, keepdims=keep)
    out -= np.log(np.add.reduce(np.exp(out), axis=axis, keepdims=keep))
    w = np.exp(out)
    return out, np.add.reduce(w * w, axis=axis)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--particles", type=int, default=1000, help="N, the filter's particles (its default 1000)")
    parser.add_argument("--batch", type=int, nargs="+", default=[5, 10, 30], help="B, the rollouts batched")
    parser.add_argument("--repeat", type=int, default=7, help="timings of each way, the fastest kept")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    print(f"one weighing of N = {args.particles} particles per rollout (microseconds for all B rollouts):")
    for b in args.batch:
        log_w = rng.normal(size=(b, args.particles))
        log_lik = rng.normal(size=(b, args.particles))
        log_lik[:, ::97] = np.nan
        rows = [weigh(log_w[i], log_lik[i]) for i in range(b)]
        together = weigh(log_w, log_lik, axis=1)
        same = all(np.array_equal(rows[i][0], together[0][i]) and rows[i][1] == together[1][i] for i in range(b))
        number = max(1, 2000 // b)
        one_by_one, at_once = [], []
        for _ in range(args.repeat):
            one_by_one.append(timeit.timeit(lambda: [weigh(log_w[i], log_lik[i]) for i in range(b)], number=number))
            at_once.append(timeit.timeit(lambda: weigh(log_w, log_lik, axis=1), number=number))
        t1, t2 = min(one_by_one) / number * 1e6, min(at_once) / number * 1e6
        print(f"  B = {b:3d}: one rollout after another {t1:8.1f} us, batched {t2:8.1f} us, "
              f"{t1 / t2:.2f}x; the same bits: {'yes' if same else 'NO'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
