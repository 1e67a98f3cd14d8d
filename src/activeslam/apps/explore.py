"""``activeslam explore``: drive one robot with a policy while SLAM runs.

Agents (thesis actions: 0 forward, 1 left, 2 right; :mod:`activeslam.policy`): the
baselines ``frontier`` (:class:`~activeslam.policy.FrontierPolicy` on the SLAM map),
``forward`` (always action 0) and ``random`` (uniform actions from a seeded generator),
or a trained network: a checkpoint directory (with ``meta.json``) or ``builtin:NAME``
(a directory under the package's ``models/``), which acts greedily (``argmax mu``) on
the depth frames of the camera it was trained with, as in ``activeslam benchmark``
(:mod:`activeslam.apps.benchmark.policies`). Only the frontier agent stops early.

The robot runs in :class:`~activeslam.envs.ActiveSLAMVectorEnv` (one robot; LiDAR only
for a baseline, LiDAR for SLAM and depth frames for a network)
with ``on_collision="respawn"``: on a collision (the thesis rule, any true LiDAR range
< 0.21 m) it is put back at the spawn, as in the thesis, and SLAM is told the known
pose: :meth:`ActiveSlam.relocate` starts a new trajectory segment in the *same* graph
and map, so the map keeps what was seen and loop closures may link the segments. The
spawn is the world's first spawn pose, or a random free pose in a world without one.

Outputs in DIR: ``metrics.json`` (:class:`~activeslam.results.ExplorationResult`),
``traj_gt.tum``, ``traj_slam.tum`` (final keyframe estimates), ``traj_odom.tum``,
``map.yaml`` + ``map.pgm``, ``d_opt.txt``, ``explore.png``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from activeslam.errors import ConfigError
from activeslam.policy import BASELINES, make_baseline
from activeslam.results import DOptStats, ExplorationResult, write_result
from activeslam.rollout import Rollout, Step
from activeslam.slam import metrics
from activeslam.slam.active_slam import SlamConfig
from activeslam.world import World, load_world, map_from_world, write_map

__all__ = ["AGENTS", "episode_picture", "explore_episode", "resolve_agent", "run_explore"]

AGENTS = BASELINES
COVERAGE_EVERY = 50
"""Steps between points of the coverage curve."""
FILES = {"gt": "traj_gt.tum", "slam": "traj_slam.tum", "odom": "traj_odom.tum",
         "map": "map.yaml", "picture": "explore.png"}  # fmt: skip


def resolve_agent(agent: str) -> str | None:
    """None for a baseline, else the agent's checkpoint directory; a one-line
    :class:`ConfigError` naming ``--agent`` and the baselines if it is neither."""
    if agent in AGENTS:
        return None
    from activeslam.apps.benchmark.policies import checkpoint_dir

    return checkpoint_dir(agent, "--agent")


def _load_agent(agent: str, checkpoint: str | None):
    """(policy, camera): a baseline (camera None, LiDAR only) or a greedy network."""
    if checkpoint is None:
        return make_baseline(agent), None
    from activeslam.apps.benchmark.policies import BenchPolicy, make_policy, network_camera

    return make_policy(BenchPolicy(agent, (checkpoint,), (agent,)), 0), network_camera(checkpoint)


def _make_env(world: World, steps: int, slam_config: SlamConfig | None, camera=None):
    """One respawning robot; LiDAR only (``camera`` None) or depth frames of ``camera``."""
    from activeslam.envs import ActiveSLAMVectorEnv
    from activeslam.sim import SimConfig

    sim = SimConfig(render_depth=False) if camera is None else SimConfig(camera=camera)
    return ActiveSLAMVectorEnv(
        1, world=world, obs="lidar" if camera is None else "depth", sim=sim,
        spawn="fixed" if world.spawns else "random", on_collision="respawn",
        max_episode_steps=steps, coverage_interval=0, slam=slam_config or SlamConfig(),
    )  # fmt: skip


@dataclass
class _Log:
    """What the run records per step: true and odometry poses, D-opt, coverage."""

    world: World
    gt: list[np.ndarray] = field(default_factory=list)
    odom: list[np.ndarray] = field(default_factory=list)
    d_opt: list[float] = field(default_factory=list)
    coverage: list[tuple[int, float]] = field(default_factory=list)
    collisions: int = 0
    every: int = COVERAGE_EVERY
    """Steps between points of the coverage curve."""

    def add(self, n: int, info: dict, slam, collided: bool = False) -> None:
        self.gt.append(np.asarray(info["pose"][0], dtype=np.float64).copy())
        self.odom.append(np.asarray(info["odometry"][0], dtype=np.float64).copy())
        self.d_opt.append(float(info["d_opt"][0]))
        self.collisions += int(collided)
        if n % self.every == 0:
            self.coverage.append((n, slam.coverage(self.world)))


def run_explore(
    agent: str,
    world: str,
    steps: int,
    seed: int,
    out: Path,
    *,
    slam_config: SlamConfig | None = None,
    progress: bool | None = None,
    stop_when_done: bool = True,
    record: str | Path | None = None,
) -> ExplorationResult:
    """Explore ``world`` for up to ``steps`` steps with ``agent``; write DIR files; return the result.

    ``agent``: a baseline name, a checkpoint directory or ``builtin:NAME`` (module docstring).
    ``stop_when_done``: the frontier agent stops early when no frontier is left.
    ``record``: also write the run's ROS 2 topics to this MCAP file (docs/ros.md; baselines).
    """
    checkpoint = resolve_agent(agent)
    if steps < 1:
        raise ConfigError(f"--steps must be >= 1, got {steps}")
    if record is not None and checkpoint is not None:
        raise ConfigError("--record: only with a baseline --agent (the recording needs LiDAR "
                          "observations; a network's are depth frames)")  # fmt: skip
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    w = load_world(world)
    policy, camera = _load_agent(agent, checkpoint)
    env = _make_env(w, steps, slam_config, camera)
    result, log = explore_episode(env, policy, agent, str(world), steps, seed,
                                  stop_when_done=stop_when_done and checkpoint is None,
                                  progress=progress, record=record)  # fmt: skip
    _write_files(out, env, log, result)
    env.close()
    return result


def explore_episode(
    env, policy, agent: str, world: str, steps: int, seed: int, *,
    stop_when_done: bool = True, progress: bool | None = None,
    record: str | Path | None = None, coverage_every: int = COVERAGE_EVERY, options=None,
) -> tuple[ExplorationResult, _Log]:  # fmt: skip
    """One run of ``policy`` in a one-robot respawning ``env`` (left open): (result, log).

    ``agent`` and ``world`` label the result; ``options`` go to the env's reset (start
    poses); ``coverage_every``: steps between points of the coverage curve.
    """
    rollout = Rollout(env, policy)
    rollout.reset(seed, options=options)
    log = _Log(env.world, every=coverage_every)
    log.add(0, rollout.info, env.slams[0])
    recorder = None
    if record is not None:
        from activeslam.ros.record import explore_recorder

        recorder = explore_recorder(record, rollout, world=world, seed=seed)
    t0 = time.perf_counter()
    n, done = _drive(rollout, log, steps, stop_when_done, progress)
    if recorder is not None:
        recorder.close()
    result = _result(agent, world, seed, steps, n, done, env, log, time.perf_counter() - t0)
    return result, log


def _drive(rollout: Rollout, log: _Log, steps: int, stop_when_done: bool, progress):
    """Act and step until ``steps`` or (frontier) no frontier is left; (steps run, done)."""
    from tqdm import tqdm

    policy, slam = rollout.policy, rollout.env.slams[0]
    bar = tqdm(total=steps, desc=f"explore {policy.name}", leave=False,
               disable=not (sys.stderr.isatty() if progress is None else progress))  # fmt: skip
    n, done = 0, False
    for n in range(1, steps + 1):
        choice = rollout.act()
        if stop_when_done and bool(getattr(policy, "exhausted", [False])[0]):
            n, done = n - 1, True
            break
        step: Step = rollout.step(choice)
        log.add(n, step.info, slam, collided=bool(step.info["collided"][0]))
        bar.update(1)
    bar.close()
    return n, done


def _result(agent, world, seed, steps, n, done, env, log: _Log, wall: float) -> ExplorationResult:
    """The run's metrics: coverage, map accuracy, ATE/RPE (no alignment: SLAM is anchored
    at the known spawn pose), distance, keyframes, loop closures, D-opt, timing."""
    slam, w = env.slams[0], log.world
    gt, odom = np.array(log.gt), np.array(log.odom)
    stamps = np.arange(len(gt)) * env.config.sim.robot.dt
    kf_steps = slam.keyframe_steps()
    kf_stamps, traj = kf_steps * env.config.sim.robot.dt, slam.trajectory()
    acc, n_known = metrics.map_accuracy(slam.occupancy_map(), w)
    cov = slam.coverage(w)
    d = np.asarray(log.d_opt)
    timing = slam.timing
    return ExplorationResult(
        agent=agent, world=world, seed=seed, steps=n, steps_requested=steps,
        exploration_complete=done, coverage=cov, coverage_curve=[*log.coverage, (n, cov)],
        map_accuracy=acc, map_known_cells=n_known,
        ate_slam=metrics.ate(stamps, gt, kf_stamps, traj)["rmse"],
        ate_odom=metrics.ate(stamps, gt, kf_stamps, odom[kf_steps])["rmse"],
        ate_odom_all_steps=metrics.ate(stamps, gt, stamps, odom)["rmse"],
        rpe_slam=metrics.rpe(stamps, gt, kf_stamps, traj)["rmse"],
        rpe_odom=metrics.rpe(stamps, gt, kf_stamps, odom[kf_steps])["rmse"],
        ate_alignment="none (SLAM anchored at the known spawn pose)",
        distance=float(env.distance[0]), keyframes=slam.n_keyframes,
        loop_closures=slam.n_loop_closures, collisions=log.collisions,
        d_opt=DOptStats(slam.config.criterion, float(d[0]), float(d[-1]), float(d.mean()),
                        float(d.max()), float(d.min())),
        wall_time_s=wall, slam_ms_per_step=1e3 * float(env.slam_seconds[0]) / max(n, 1),
        slam_keyframe_ms=1e3 * timing["keyframe_s"] / max(timing["n_keyframe"], 1),
        slam_loop_attempt_ms=1e3 * timing["loop_s"] / max(timing["n_loop_attempt"], 1),
        files=dict(FILES),
    )  # fmt: skip


def _write_files(out: Path, env, log: _Log, result: ExplorationResult) -> None:
    slam = env.slams[0]
    gt, odom = np.array(log.gt), np.array(log.odom)
    dt = env.config.sim.robot.dt
    metrics.write_tum(out / FILES["gt"], np.arange(len(gt)) * dt, gt)
    metrics.write_tum(out / FILES["slam"], slam.keyframe_steps() * dt, slam.trajectory())
    metrics.write_tum(out / FILES["odom"], np.arange(len(gt)) * dt, odom)
    occ = slam.occupancy_map()
    write_map(occ, out / FILES["map"])
    np.savetxt(
        out / "d_opt.txt", np.asarray(log.d_opt), fmt="%.9g", header="D-opt (criterion) per step"
    )
    _picture(out / FILES["picture"], log.world, occ, gt, slam.trajectory(), odom, slam, result)
    write_result(out / "metrics.json", result)


def episode_picture(path: str | Path, env, log: _Log, result: ExplorationResult) -> None:
    """``explore.png``'s picture of a run (SLAM map, true / odometry / SLAM paths) at ``path``."""
    slam = env.slams[0]
    gt, odom = np.array(log.gt), np.array(log.odom)
    _picture(path, log.world, slam.occupancy_map(), gt, slam.trajectory(), odom, slam, result)


def _picture(path, world, occ, gt, traj, odom, slam, result) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7), dpi=110)
    rows, cols = occ.data.shape
    ox, oy = occ.origin[:2]
    ext = (ox, ox + cols * occ.resolution, oy, oy + rows * occ.resolution)
    img = np.full(occ.data.shape, 0.75)
    img[occ.data == 0] = 1.0
    img[occ.data == 100] = 0.0
    truth = map_from_world(world)
    tr, tc = truth.data.shape
    tox, toy = truth.origin[:2]
    if tr >= 2 and tc >= 2:  # a contour needs a 2x2 grid at least
        ax.contour(
            np.linspace(tox, tox + tc * truth.resolution, tc),
            np.linspace(toy, toy + tr * truth.resolution, tr),
            truth.data > 50,
            levels=[0.5],
            colors="tab:gray",
            linewidths=0.4,
        )
    ax.imshow(img, cmap="gray", vmin=0, vmax=1, origin="lower", extent=ext, alpha=0.9)
    ax.plot(gt[:, 0], gt[:, 1], color="tab:green", lw=1.0, label="ground truth")
    ax.plot(odom[:, 0], odom[:, 1], color="tab:red", lw=0.8, ls="--", label="odometry")
    ax.plot(traj[:, 0], traj[:, 1], color="tab:blue", lw=1.0, label="SLAM (keyframes)")
    for e in slam.loop_edges:
        a, b = traj[e.i], traj[e.j]
        ax.plot([a[0], b[0]], [a[1], b[1]], color="tab:orange", lw=1.2)
    ax.plot([], [], color="tab:orange", label=f"loop closures ({len(slam.loop_edges)})")
    ax.set_title(
        f"{result.agent} on {result.world}: coverage {result.coverage:.0%}, "
        f"ATE {result.ate_slam:.3f} m (odom {result.ate_odom:.3f} m)",
        fontsize=9,
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
