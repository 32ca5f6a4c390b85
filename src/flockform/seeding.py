"""Per-member random streams derived from one seed, the same on every call."""

from __future__ import annotations

import numpy as np

__all__ = ["child_seeds"]


def child_seeds(seed: int | np.random.SeedSequence, n: int) -> list[np.random.SeedSequence]:
    """The first ``n`` children of ``SeedSequence(seed)``, without side effects.

    Equal to ``np.random.SeedSequence(seed).spawn(n)``; when ``seed`` is already a
    ``SeedSequence`` it is not advanced (``spawn`` would be), so the same
    argument always gives the same children.

    Parameters
    ----------
    seed : int or numpy.random.SeedSequence
    n : int
        Number of children, ``n >= 0``.

    Returns
    -------
    list of numpy.random.SeedSequence, length n
    """
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, k), pool_size=ss.pool_size) for k in range(n)]
