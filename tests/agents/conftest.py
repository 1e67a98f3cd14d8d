"""Fixtures of the agent tests: an env factory that kills a training run mid-way."""

from __future__ import annotations

import pytest

from activeslam.envs import ActiveSLAMVectorEnv


class Killed(Exception):
    """What a dying env raises: the training run stops as if killed."""


@pytest.fixture
def dying_env():
    """``dying_env(k)``: an ``env_factory`` for the trainer whose envs raise :class:`Killed`
    at the k-th ``step`` call counted over all of them (``.Killed`` is the exception)."""

    def make(at_step: int):
        calls = {"n": 0}

        def factory(n, **kw):
            env = ActiveSLAMVectorEnv(n, **kw)
            step = env.step

            def step_and_maybe_die(actions):
                calls["n"] += 1
                if calls["n"] == at_step:
                    raise Killed
                return step(actions)

            env.step = step_and_maybe_die
            return env

        return factory

    make.Killed = Killed
    return make
