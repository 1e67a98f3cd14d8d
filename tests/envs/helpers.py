"""Shared helpers of the env tests."""

from __future__ import annotations

import math

import numpy as np

WALL_POSE = (0.0, 0.0, math.pi / 2)
"""circuit2: facing the top corridor wall (y = 0.75 m) from the spawn; forward hits it."""


def drive_forward_until_done(env, max_steps: int = 200):
    """Step action 0 until the episode ends; returns the list of (obs, r, term, trunc, info)."""
    out = []
    for _ in range(max_steps):
        out.append(env.step(0))
        if out[-1][2] or out[-1][3]:
            break
    return out


def assert_same(a, b, where=""):
    """Bit-for-bit equality of nested obs/info structures."""
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            assert_same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, tuple | list):
        assert len(a) == len(b), where
        for k, (x, y) in enumerate(zip(a, b, strict=True)):
            assert_same(x, y, f"{where}[{k}]")
    else:
        a_arr, b_arr = np.asarray(a), np.asarray(b)
        assert a_arr.shape == b_arr.shape, where
        assert a_arr.dtype == b_arr.dtype or a_arr.dtype.kind == b_arr.dtype.kind, where
        assert np.array_equal(a_arr, b_arr, equal_nan=True), where
