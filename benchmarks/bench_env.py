"""Env throughput: full ``ActiveSLAM-v0`` steps (sensors + SLAM + reward) per second, one core.

Target (issue 4): >= 3,000 env-steps/s for :class:`ActiveSLAMVectorEnv` with 16
robots and random actions (autoresets included). Also measures the single env
and splits a vector step into simulator (steps and resets), SLAM (update, reset,
coverage) and env overhead (reward, sanitising, observations, info, autoreset
bookkeeping). The last line printed is
one JSON object. ``--quick`` runs a short version.

    python benchmarks/bench_env.py [--quick] [--robots 16] [--steps 1500]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402


def _pin_one_core() -> int | None:
    try:
        cpu = min(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cpu})
        return cpu
    except (AttributeError, OSError):
        return None


class _Timer:
    """Wraps a callable and accumulates its wall time."""

    def __init__(self, fn):
        self.fn, self.total = fn, 0.0

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = self.fn(*args, **kwargs)
        self.total += time.perf_counter() - t0
        return out


class _Accumulate:
    """Wraps a callable, adding its wall time to another timer."""

    def __init__(self, fn, timer: _Timer):
        self.fn, self.timer = fn, timer

    def __call__(self, *args, **kwargs):
        t0 = time.perf_counter()
        out = self.fn(*args, **kwargs)
        self.timer.total += time.perf_counter() - t0
        return out


def _random_actions(rng, shape, forward_prob: float | None) -> np.ndarray:
    """Uniform actions, or forward with probability ``forward_prob`` (else a turn)."""
    if forward_prob is None:
        return rng.integers(0, 3, shape)
    return np.where(rng.random(shape) < forward_prob, 0, rng.integers(1, 3, shape))


def bench_vector(
    n: int, steps: int, seed: int = 0, split: bool = False, forward_prob: float | None = None
) -> dict:
    from activeslam.envs import ActiveSLAMVectorEnv

    env = ActiveSLAMVectorEnv(n)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for _ in range(20):  # warm-up (JIT caches, first keyframes)
        env.step(rng.integers(0, 3, n))
    eng = env._engine
    timers = {}
    if split:
        sim_timer = timers["sim"] = eng.sim.step = _Timer(eng.sim.step)
        eng.sim.reset = _Accumulate(eng.sim.reset, sim_timer)
        slam_timer = _Timer(None)
        for slam in eng.slams:
            for name in ("update", "coverage", "reset", "uncertainty"):
                setattr(slam, name, _Accumulate(getattr(slam, name), slam_timer))
        timers["slam"] = slam_timer
    actions = _random_actions(rng, (steps, n), forward_prob)
    ends = 0
    keyframes = 0
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, info = env.step(a)
        ends += int(np.count_nonzero(term | trunc))
        keyframes += int(np.count_nonzero(info["keyframe"]))
    wall = time.perf_counter() - t0
    out = {
        "env_steps_per_s": n * steps / wall,
        "ms_per_batch_step": 1e3 * wall / steps,
        "episode_ends": ends,
        "keyframes": keyframes,
    }
    if split:
        sim_s, slam_s = timers["sim"].total, timers["slam"].total
        out["split_ms_per_batch_step"] = {
            "sim": 1e3 * sim_s / steps,
            "slam": 1e3 * slam_s / steps,
            "env_overhead": 1e3 * (wall - sim_s - slam_s) / steps,
        }
    return out


def bench_single(steps: int, seed: int = 0) -> dict:
    from activeslam.envs import ActiveSLAMEnv

    env = ActiveSLAMEnv()
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for _ in range(20):
        env.step(int(rng.integers(3)))
    actions = rng.integers(0, 3, steps).tolist()
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    wall = time.perf_counter() - t0
    return {"env_steps_per_s": steps / wall, "ms_per_step": 1e3 * wall / steps}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=16)
    parser.add_argument("--steps", type=int, default=1500, help="vector env steps")
    parser.add_argument("--quick", action="store_true", help="a short run")
    parser.add_argument(
        "--forward-prob",
        type=float,
        default=None,
        help="also time a policy that drives forward with this probability (more keyframes)",
    )
    args = parser.parse_args()
    cpu = _pin_one_core()
    steps = 150 if args.quick else args.steps
    n = args.robots
    vec = bench_vector(n, steps)
    vec_split = bench_vector(n, max(50, steps // 3), seed=1, split=True)
    single = bench_single(max(200, steps))
    fwd = None
    if args.forward_prob is not None:
        fwd = bench_vector(n, steps, seed=2, split=True, forward_prob=args.forward_prob)
    print(f"vector env, {n} robots: {vec['env_steps_per_s']:.0f} env-steps/s")
    split = vec_split["split_ms_per_batch_step"]
    print("  per batch step [ms]: " + ", ".join(f"{k} {v:.3f}" for k, v in split.items()))
    print(f"single env: {single['env_steps_per_s']:.0f} env-steps/s")
    result = {
        "bench": "env",
        "quick": args.quick,
        "robots": n,
        "steps": steps,
        "pinned_cpu": cpu,
        "vector_env_steps_per_s": round(vec["env_steps_per_s"], 1),
        "vector_ms_per_batch_step": round(vec["ms_per_batch_step"], 3),
        "vector_episode_ends": vec["episode_ends"],
        "vector_keyframes": vec["keyframes"],
        "split_ms_per_batch_step": {k: round(v, 3) for k, v in split.items()},
        "single_env_steps_per_s": round(single["env_steps_per_s"], 1),
        "target_env_steps_per_s": 3000,
    }
    if fwd is not None:
        print(f"forward-biased ({args.forward_prob}): {fwd['env_steps_per_s']:.0f} env-steps/s")
        result["forward_biased"] = {
            "forward_prob": args.forward_prob,
            "env_steps_per_s": round(fwd["env_steps_per_s"], 1),
            "keyframes": fwd["keyframes"],
            "episode_ends": fwd["episode_ends"],
            "split_ms_per_batch_step": {
                k: round(v, 3) for k, v in fwd["split_ms_per_batch_step"].items()
            },
        }
    print(json.dumps(result))


if __name__ == "__main__":
    main()
