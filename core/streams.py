"""The run's random streams: one per named component, split from the run's seed.

Each component (the world draws, the truth parameters, each sensor, each fault) draws from the
generator seeded by ``(seed, crc32(name))``, so adding a component, or changing how many
numbers one of them draws, leaves every other component's draws as they were.
"""

from __future__ import annotations

import zlib

import numpy as np


def stream(seed: int, name: str) -> np.random.Generator:
    """The random stream of the component called ``name`` in the run seeded ``seed``."""
    return np.random.default_rng(np.random.SeedSequence([int(seed), zlib.crc32(name.encode())]))
