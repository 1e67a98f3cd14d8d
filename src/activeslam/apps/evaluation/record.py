"""``activeslam evaluate --record FILE.mcap``: one robot-epoch of the clean level as ROS 2
topics (docs/ros.md).

The recorded epoch is epoch 0 of the clean level: the same env seed and (protocol v2)
start pose as in the evaluation, the same acting mode, run once more on one robot with
the env also returning LiDAR (``obs="dict"``; the policy sees the depth frame as before).
Its records and cached levels are not touched.
"""

from __future__ import annotations

from pathlib import Path

from activeslam.apps.evaluation.config import EvalConfig, eval_seed
from activeslam.apps.evaluation.level import (
    checkpoint_world,
    env_kwargs,
    level_policy,
    start_options,
)
from activeslam.policy import OVERRIDE_THRESHOLD
from activeslam.rollout import EpochStats, Rollout

__all__ = ["record_epoch"]


def record_epoch(checkpoint, cfg: EvalConfig, path: str | Path) -> dict:
    """Record epoch 0 of the clean level to ``path``; returns its return and steps."""
    from activeslam.envs import ActiveSLAMVectorEnv
    from activeslam.ros.record import explore_recorder

    threshold = OVERRIDE_THRESHOLD if cfg.threshold is None else cfg.threshold
    _, _, _, policy = level_policy(checkpoint, cfg, "none", 0.0, threshold)
    env = ActiveSLAMVectorEnv(1, **{**env_kwargs(checkpoint, cfg), "obs": "dict"})
    try:
        rollout = Rollout(env, policy)
        rollout.reset([eval_seed(cfg.seed, "none", 0.0, 0)], options=start_options(env, cfg, [0]))
        world = cfg.world or checkpoint_world(checkpoint)
        recorder = explore_recorder(path, rollout, world=str(world), seed=cfg.seed,
                                    source="activeslam evaluate")  # fmt: skip
        stats = EpochStats(1)
        for step in rollout.run(cfg.epoch_steps):
            stats.add(step)
        recorder.close()
    finally:
        env.close()
    return {"return": float(stats.returns[0]), "steps": cfg.epoch_steps}
