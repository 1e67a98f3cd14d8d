"""The thesis's figures from evaluation and training runs (matplotlib Agg; PNG and SVG).

- :func:`training_curves`: Fig 4.1, epoch return over env steps (moving average);
- :func:`learning_curves`: the same per method, the mean over training seeds with its
  95 % band across seeds;
- :func:`reward_per_level`: Figs 4.3/4.5 (one panel per agent) and 4.4/4.6 (both
  agents on one axis: Bayes solid, DET dotted): moving average of epoch return over
  evaluation epochs, a line per level;
- :func:`variance_vs_snr`: Fig 4.7, the Bayes agent's action variance vs SNR;
- :func:`reward_vs_snr`: Fig 4.8, max (top) and average (bottom) epoch return vs SNR;
- :func:`trajectories`: the SLAM map and the robot's path in a clean and a noisy epoch;
- :func:`frames`: the depth frame the agent saw, clean and perturbed (Fig 4.2).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy import stats

from activeslam.report.collect import EvalRun, TrainRun
from activeslam.results import LevelSummary

__all__ = [
    "training_curves",
    "reward_per_level",
    "variance_vs_snr",
    "reward_vs_snr",
    "trajectories",
    "frames",
    "save",
]

_AGENT_STYLE = {"bayes": "-", "det": ":", "bayes+override": "--", "det+override": "-."}
_AGENT_NAME = {"bayes": "Bayes", "det": "DET", "bayes+override": "Bayes+override"}
_NOISE_COLOR = {
    "gaussian": "tab:blue",
    "fgsm": "tab:red",
    "pgd": "tab:green",
    "stealth": "tab:purple",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def save(fig, out: Path, name: str) -> list[Path]:
    """Write ``name.png`` and ``name.svg``; close the figure."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / f"{name}.png", out / f"{name}.svg"]
    fig.savefig(paths[0], dpi=110, bbox_inches="tight")
    fig.savefig(paths[1], bbox_inches="tight")
    _plt().close(fig)
    return paths


def moving_average(x, window: int) -> np.ndarray:
    """Trailing moving average (shorter window at the start), as the thesis's curves."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return x
    c = np.cumsum(np.r_[0.0, x])
    idx = np.arange(1, x.size + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def full_epochs(rows: list[dict[str, float]]) -> list[dict[str, float]]:
    """The rows of complete epochs: a run whose budget is not a whole number of epochs
    ends with a shorter one (e.g. 300k steps = 12.5 epochs of 24k), whose return sums
    fewer steps and is not comparable; it is left out of the curve."""
    steps = np.array([r.get("step", np.nan) for r in rows], dtype=float)
    if len(steps) < 2 or not np.all(np.isfinite(steps)):
        return rows
    length = np.diff(np.concatenate([[0.0], steps]))
    full = np.median(length)
    return [r for r, n in zip(rows, length, strict=True) if n >= full]


def training_curves(trains: list[TrainRun], out: Path) -> list[Path]:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for tr in trains:
        rows = full_epochs(tr.rows)
        steps = [r.get("step", np.nan) for r in rows]
        ret = [r.get("epoch/return_mean", np.nan) for r in rows]
        color = "tab:blue" if tr.agent == "bayes" else "tab:red"
        ax.plot(steps, ret, color=color, alpha=0.3, lw=0.8)
        ax.plot(steps, moving_average(ret, 10), color=color, label=f"{tr.agent} ({tr.path.name})")
    _return_axes(ax, "Training (thesis Fig 4.1): Bayes blue, DET red; moving average of 10")
    return save(fig, out, "fig4_1_training")


def _return_axes(ax, title: str) -> None:
    """Label a training-return-against-steps axis."""
    ax.set_xlabel("env steps")
    ax.set_ylabel("epoch return (mean over robots)")
    ax.set_title(title)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)


def _method_color(method: str, k: int) -> str:
    fixed = {"det": "tab:red", "bayes": "tab:blue"}
    return fixed.get(method, ("tab:green", "tab:purple", "tab:orange", "tab:brown")[k % 4])


def seed_band(runs: list[TrainRun]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(steps, mean, 95 % t half-width) of the epoch return across ``runs``, on the epoch
    steps that every run reached (the first run's grid; the others interpolated onto it).
    The half-width is NaN with one run."""
    curves = []
    for tr in runs:
        rows = full_epochs(tr.rows)
        curves.append((np.array([r.get("step", np.nan) for r in rows], dtype=float),
                       np.array([r.get("epoch/return_mean", np.nan) for r in rows], dtype=float)))  # fmt: skip
    last = min(s[-1] for s, _ in curves)
    grid = curves[0][0][curves[0][0] <= last]
    y = np.array([np.interp(grid, s, r) for s, r in curves])
    n = len(curves)
    half = (stats.t.ppf(0.975, n - 1) * y.std(axis=0, ddof=1) / np.sqrt(n) if n > 1
            else np.full(grid.shape, np.nan))  # fmt: skip
    return grid, y.mean(axis=0), half


def learning_curves(trains: list[TrainRun], out: Path) -> list[Path]:
    """Epoch return against training steps per method: the mean over training seeds and
    its 95 % t band across seeds (each seed's curve faint)."""
    methods = sorted({t.method for t in trains})
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for k, method in enumerate(methods):
        runs = [t for t in trains if t.method == method and full_epochs(t.rows)]
        if not runs:
            continue
        color = _method_color(method, k)
        steps, mean, half = seed_band(runs)
        ax.plot(steps, mean, color=color, label=f"{method} ({len(runs)} seeds)")
        if len(runs) > 1:
            ax.fill_between(steps, mean - half, mean + half, color=color, alpha=0.2, lw=0)
    _return_axes(ax, "Learning curves: mean over training seeds, 95 % t band across seeds")
    return save(fig, out, "learning_curves")


def _levels_of(run: EvalRun) -> list[str]:
    return [s.label for s in run.levels]


def _curves(runs: list[EvalRun], label: str) -> np.ndarray:
    """Epoch returns of ``label`` in epoch order (seeds concatenated)."""
    ret = []
    for r in sorted(runs, key=lambda r: r.seed):
        recs = sorted((x for x in r.records if x.label == label), key=lambda x: x.epoch)
        ret += [x.return_ for x in recs]
    return np.asarray(ret)


def reward_per_level(evals: list[EvalRun], noise: str, out: Path, window: int = 10) -> list[Path]:
    """Figs 4.3/4.5 (panels per agent) and 4.4/4.6 (agents together)."""
    plt = _plt()
    runs = [r for r in evals if r.noise == noise]
    agents = [a for a in ("det", "bayes", "bayes+override") if any(r.agent == a for r in runs)]
    if not agents:
        return []
    labels: list[str] = []
    for r in runs:
        labels += [x for x in _levels_of(r) if x not in labels]
    cmap = plt.get_cmap("viridis")
    colors = {lb: cmap(i / max(1, len(labels) - 1)) for i, lb in enumerate(labels)}
    fig_no = {"gaussian": ("4_3", "4_4"), "fgsm": ("4_5", "4_6")}.get(
        noise, (noise, noise + "_both")
    )
    paths = []
    fig, axes = plt.subplots(len(agents), 1, figsize=(7, 2.8 * len(agents)), squeeze=False)
    for ax, agent in zip(axes[:, 0], agents, strict=True):
        rs = [r for r in runs if r.agent == agent]
        for lb in labels:
            y = _curves(rs, lb)
            if y.size:
                ax.plot(moving_average(y, window), color=colors[lb], label=lb)
        ax.set_title(f"{_AGENT_NAME.get(agent, agent)} under {noise}")
        ax.set_ylabel("epoch return (moving avg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=4)
    axes[-1, 0].set_xlabel("evaluation epoch")
    paths += save(fig, out, f"fig{fig_no[0]}_{noise}_per_agent")
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for agent in agents:
        rs = [r for r in runs if r.agent == agent]
        for lb in labels:
            y = _curves(rs, lb)
            if y.size:
                ax.plot(
                    moving_average(y, window),
                    _AGENT_STYLE.get(agent, "-"),
                    color=colors[lb],
                    label=f"{_AGENT_NAME.get(agent, agent)} {lb}",
                )
    ax.set_title(f"{noise}: Bayes solid, DET dotted (thesis Fig {fig_no[1].replace('_', '.')})")
    ax.set_xlabel("evaluation epoch")
    ax.set_ylabel("epoch return (moving avg)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=3)
    paths += save(fig, out, f"fig{fig_no[1]}_{noise}_both")
    return paths


def _series(
    evals: list[EvalRun], agent: str, noise: str, key: Callable[[LevelSummary], float | None]
) -> tuple[np.ndarray, np.ndarray]:
    """(SNR, value) per level, averaged over seeds, sorted by SNR; clean level excluded, and
    values that are None or not finite (``null`` in ``metrics.json``)."""
    rows: dict[str, list[tuple[float, float]]] = {}
    for r in evals:
        if r.agent != agent or r.noise != noise:
            continue
        for s in r.levels:
            if s.label == "clean" or s.snr_db is None:
                continue
            v = key(s)
            if v is not None and math.isfinite(v):
                rows.setdefault(s.label, []).append((s.snr_db, v))
    if not rows:
        return np.zeros(0), np.zeros(0)
    pts = np.array([np.mean(v, axis=0) for v in rows.values()])
    order = np.argsort(pts[:, 0])
    return pts[order, 0], pts[order, 1]


def variance_vs_snr(evals: list[EvalRun], out: Path) -> list[Path]:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    any_line = False
    for noise, style in (("gaussian", ":o"), ("fgsm", "-s"), ("pgd", "--^"), ("stealth", "-.v")):
        x, y = _series(evals, "bayes", noise, lambda s: s.variance)
        if x.size:
            any_line = True
            ax.plot(x, y, style, color="tab:blue", label=f"Bayes, {noise}")
    if not any_line:
        plt.close(fig)
        return []
    ax.set_xlabel("SNR [dB]")
    ax.set_ylabel("action variance Σ[â, â]")
    ax.set_title("Action variance vs SNR (thesis Fig 4.7)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return save(fig, out, "fig4_7_variance_vs_snr")


def reward_vs_snr(evals: list[EvalRun], out: Path) -> list[Path]:
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(6, 6), sharex=True)
    any_line = False
    stats = (("max", lambda s: s.return_.max), ("average", lambda s: s.return_.mean))
    for ax, (stat, value) in zip(axes, stats, strict=True):
        for agent in ("bayes", "det", "bayes+override"):
            for noise in ("gaussian", "fgsm", "pgd", "stealth"):
                x, y = _series(evals, agent, noise, value)
                if x.size:
                    any_line = True
                    ax.plot(
                        x, y, _AGENT_STYLE.get(agent, "-"), marker="o", ms=3,
                        color=_NOISE_COLOR[noise], label=f"{_AGENT_NAME.get(agent, agent)}, {noise}",
                    )  # fmt: skip
        ax.set_ylabel(f"{stat} epoch return")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    if not any_line:
        plt.close(fig)
        return []
    axes[0].set_title("Reward vs SNR (thesis Fig 4.8): Bayes solid, DET dotted")
    axes[1].set_xlabel("SNR [dB]")
    return save(fig, out, "fig4_8_reward_vs_snr")


def _load_traj(run: EvalRun, label: str):
    stem = run.path / "trajectories" / label.replace(":", "_")
    npz, js = Path(f"{stem}.npz"), Path(f"{stem}.json")
    if not npz.exists():
        return None
    arrays = dict(np.load(npz))
    meta = json.loads(js.read_text())
    return arrays, meta


def _pick_runs(evals: list[EvalRun]) -> list[tuple[EvalRun, str, str]]:
    """(run, clean label, strongest label) per agent and noise, lowest seed."""
    picks = []
    for r in sorted(evals, key=lambda r: (r.agent, r.noise, r.seed)):
        labels = _levels_of(r)
        if "clean" in labels and len(labels) > 1:
            key = (r.agent, r.noise)
            if key not in {(p[0].agent, p[0].noise) for p in picks}:
                picks.append((r, "clean", labels[-1]))
    return picks


def trajectories(evals: list[EvalRun], out: Path) -> list[Path]:
    """SLAM map + path of the first epoch, clean vs the strongest level, per agent and noise."""
    from activeslam.sim.picture import draw_world
    from activeslam.world import load_world

    plt = _plt()
    paths = []
    worlds: dict[str, object] = {}
    for run, clean, noisy in _pick_runs(evals):
        wname = run.result.world
        if wname not in worlds:
            worlds[wname] = load_world(wname)
        world = worlds[wname]
        fig, axes = plt.subplots(1, 2, figsize=(9, 4.2))
        for ax, label in zip(axes, (clean, noisy), strict=True):
            got = _load_traj(run, label)
            draw_world(ax, world, alpha=0.35)
            if got is None:
                continue
            arrays, meta = got
            occ = arrays["map_data"].astype(float)
            res = meta["map_resolution"]
            ox, oy = arrays["map_origin"][:2]
            rows, cols = occ.shape
            img = np.ma.masked_where(occ < 0, occ)
            ax.imshow(img, origin="lower", cmap="Greys", vmin=0, vmax=100, alpha=0.6,
                      extent=(ox, ox + cols * res, oy, oy + rows * res))  # fmt: skip
            p = arrays["poses"]
            if p.size:
                ax.plot(p[:, 0], p[:, 1], color="tab:blue", lw=0.8)
                c = arrays["collisions"]
                if c.size:
                    ax.plot(p[c, 0], p[c, 1], "rx", ms=6, label="collision")
                    ax.legend(fontsize=7, loc="lower right")
            ax.set_title(f"{_AGENT_NAME.get(run.agent, run.agent)} {label}: epoch 0", fontsize=9)
        name = f"trajectory_{run.agent.replace('+', '_')}_{run.noise}"
        paths += save(fig, out, name)
    return paths


def frames(evals: list[EvalRun], out: Path) -> list[Path]:
    """The frame the agent saw (step 10 of epoch 0) at each level (thesis Fig 4.2)."""
    plt = _plt()
    paths = []
    for run, _, _ in _pick_runs(evals):
        labels = _levels_of(run)
        imgs = []
        for lb in labels:
            got = _load_traj(run, lb)
            if got is not None and "frame_seen" in got[0]:
                imgs.append((lb, got[0]["frame_seen"]))
        if len(imgs) < 2:
            continue
        fig, axes = plt.subplots(1, len(imgs), figsize=(1.8 * len(imgs), 2.2), squeeze=False)
        vmax = float(max(np.abs(im).max() for _, im in imgs[:1])) or 1.0
        for ax, (lb, im) in zip(axes[0], imgs, strict=True):
            ax.imshow(im, cmap="viridis", vmin=0, vmax=vmax)
            ax.set_title(lb, fontsize=7)
            ax.set_xticks([])
            ax.set_yticks([])
        fig.suptitle(f"depth seen by {run.agent} [m] (thesis Fig 4.2)", fontsize=8)
        paths += save(fig, out, f"frames_{run.agent.replace('+', '_')}_{run.noise}")
    return paths
