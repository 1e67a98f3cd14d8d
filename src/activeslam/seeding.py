"""Seeds: one derivation and the named salts that keep random streams apart.

Every seed the project derives from a user seed goes through :func:`derive_seed`
(NumPy's ``SeedSequence`` hashing of the integer keys, Salmon et al. 2011 /
O'Neill 2014), so two streams that differ in any key are independent. The salts
below are the extra keys that separate streams drawn from the same user seed;
their values are fixed forever (changing one changes every result drawn with it).
"""

from __future__ import annotations

import zlib

import numpy as np

__all__ = [
    "BASELINE_SALT",
    "MONITOR_SALT",
    "NOISE_SALT",
    "SEED_HIGH",
    "WRAPPER_SALT",
    "derive_seed",
    "label_key",
]

NOISE_SALT = 0x0015E
"""Per-robot perturbation noise of an evaluation epoch: ``default_rng([env_seed, NOISE_SALT])``."""
BASELINE_SALT = 0xBA5E
"""Random baseline policy's actions: ``default_rng([env_seed, BASELINE_SALT])``."""
MONITOR_SALT = 0x3017_0C
"""Calibration epochs of ``evaluate --monitor``: their evaluation seed is
``derive_seed(seed, MONITOR_SALT)``, so they are other epochs than the evaluation's."""
WRAPPER_SALT = 0x5EED_0B5
"""Observation-noise wrappers: separates their stream from the env's own."""
SEED_HIGH = 2**63 - 1
"""Upper bound (exclusive) of a seed drawn from a generator."""


def derive_seed(*keys: int) -> int:
    """A seed in ``[0, 2**31 - 1)`` from integer ``keys`` (``SeedSequence(keys)``'s first word).

    ``derive_seed(seed, epoch)`` is the trainer's epoch reset seed and
    ``derive_seed(seed, label_key(label), epoch)`` an evaluation epoch's.
    """
    state = np.random.SeedSequence([int(k) for k in keys]).generate_state(1)[0]
    return int(state % (2**31 - 1))


def label_key(label: str) -> int:
    """A stable integer key of a text label (CRC-32), for :func:`derive_seed`."""
    return zlib.crc32(label.encode())
