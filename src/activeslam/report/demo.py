"""``activeslam demo``: the README's main job on the built-in default world.

It grows with the project. Today it renders the default world (robot, LiDAR
rays, depth image), drives a short seeded random-walk episode in the batched
simulator, writes the episode as a GIF and the run's figures to
``OUT/metrics.json``, and runs SLAM-based frontier exploration when the SLAM
stage is installed.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

__all__ = ["run_demo"]


def _random_walk(world, steps: int, seed: int, out: Path) -> dict:
    from activeslam.sim import THESIS_ACTIONS, BatchSimulator
    from activeslam.sim.picture import _plt, draw_robot, draw_world, figure_to_rgb, write_gif

    plt = _plt()
    sim = BatchSimulator(world, 1, seed=seed)
    rng = np.random.default_rng(seed)
    step = sim.reset(np.asarray(world.spawns[0])[None])
    frames, collisions, path = [], 0, [step.pose[0].copy()]
    t0 = time.perf_counter()
    fig, (ax, axd) = plt.subplots(1, 2, figsize=(8, 4), gridspec_kw={"width_ratios": [2, 1]})
    action = 0
    for k in range(steps):
        # a persistent random walk: keep the last action with probability 0.8
        if rng.random() > 0.8:
            action = int(rng.integers(0, 3))
        step = sim.step(THESIS_ACTIONS.to_velocity([action]))
        if step.collided[0]:
            collisions += 1
            step = sim.reset(np.asarray(world.spawns[0])[None])
        path.append(step.pose[0].copy())
        if k % 10 == 0:
            ax.clear()
            axd.clear()
            draw_world(ax, world)
            p = np.asarray(path)
            ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=0.8)
            draw_robot(ax, step, sim, ray_every=12)
            ax.set_title(f"step {k}")
            axd.imshow(step.depth[0, 0], cmap="viridis", vmin=0, vmax=sim.config.camera.far)
            axd.set_title("depth [m]")
            axd.set_xticks([])
            axd.set_yticks([])
            frames.append(figure_to_rgb(fig))
    plt.close(fig)
    gif = write_gif(frames, out / "random_walk.gif", fps=8)
    return {
        "steps": steps,
        "collisions": collisions,
        "seconds": time.perf_counter() - t0,
        "gif": str(gif.name),
    }


def run_demo(
    out: Path, *, quick: bool = False, world_name: str = "circuit2", seed: int = 0
) -> Path:
    """Run the demo into ``out``; returns the path of the main result file."""
    from activeslam.sim.picture import render_world_picture
    from activeslam.world import load_world

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    world = load_world(world_name)
    metrics: dict = {"world": world_name, "seed": seed}
    picture = render_world_picture(world, out / "world.png", seed=seed)
    metrics["world_picture"] = picture.name
    metrics["random_walk"] = _random_walk(world, 60 if quick else 300, seed, out)
    try:
        from activeslam.slam.explore import run_explore
    except ImportError:
        run_explore = None
    if run_explore is not None:
        metrics["explore"] = run_explore(
            agent="frontier",
            world=world_name,
            steps=200 if quick else 1500,
            seed=seed,
            out=out / "explore",
        )
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
    print(json.dumps(metrics, indent=2, default=float))
    return out / "metrics.json"
