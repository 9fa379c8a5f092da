"""Independent random streams of one run's seed, shared by the environment and the sensors.

``random_stream(seed_entropy(seed), key)`` is the stream ``key`` of ``seed``:
``SeedSequence(seed, spawn_key=(key,))``, which is what ``SeedSequence(seed).spawn(n)[key]``
gives. The same seed thus gives bit-identical draws per stream whatever else draws.
"""

from __future__ import annotations

import numpy as np

# Independent random streams of one seed: SeedSequence(seed, spawn_key=(key,)), which is what
# SeedSequence(seed).spawn(n)[key] gives.
STREAM_CURRENT, STREAM_WAVES, STREAM_WIND, STREAM_SENSOR = 0, 1, 2, 3


def seed_entropy(seed) -> int:
    """The entropy of ``seed``: the seed itself, or fresh entropy (recorded) for ``None``."""
    if seed is None:
        return int(np.random.SeedSequence().entropy)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r} is not allowed; it must be an integer >= 0 or None")
    return int(seed)


def random_stream(entropy: int, key: int) -> np.random.Generator:
    """Generator of the independent stream ``key`` of the seed ``entropy``."""
    return np.random.default_rng(np.random.SeedSequence(entropy, spawn_key=(key,)))
