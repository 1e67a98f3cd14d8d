"""The robustness protocol: evaluation epochs of an agent under each perturbation level.

Protocol (thesis section 4.3, DESIGN.md; ``docs/robustness.md``):

- one *level* = one perturbation (noise kind and sigma/eps) applied to every depth
  frame the actor sees; the env itself is untouched;
- one *epoch* = ``epoch_steps`` (thesis 1500) steps of one robot from a reset seeded
  by ``(seed, noise, level, epoch)``; a collision ends the Gymnasium episode, the
  vector env autoresets the robot (that step's action is ignored, reward 0) and the
  epoch goes on, as in the thesis code and the trainer. ``robots`` robot-epochs run
  in parallel in one :class:`~activeslam.envs.ActiveSLAMVectorEnv` (each robot-epoch
  is one epoch sample); a level needs ``ceil(epochs / robots)`` rounds;
- actions are greedy (``argmax mu``) by default, or the thesis's uncertainty-aware
  override (``mode="override"``) with a fixed threshold or one calibrated on clean
  frames by the :class:`~activeslam.robustness.UncertaintyMonitor`;
- per epoch: return (sum of rewards over the epoch), collisions, SLAM map coverage
  (max over the epoch), mean action variance ``Sigma[a_hat, a_hat]`` of the
  predicted action on the perturbed frame, mean SNR [dB] of the perturbation added
  (per frame ``10 log10(sum x^2 / sum n^2)``, then averaged in dB), override count;
- per level: thesis Max and Avg of the epoch returns, median, 95% CIs; the
  uncertainty monitor's AUROC and detection rate (clean vs perturbed frames).

The critic is not used at evaluation (the thesis code fed the noisy frame to the
critic too, which only matters for training). Levels are independent: they may run
in parallel processes (``workers``) with results identical to a serial run, since
every level's numbers depend only on the config, the checkpoint and the level.
"""

from __future__ import annotations

import csv
import json
import math
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from multiprocessing import get_context
from pathlib import Path
from typing import Any

import numpy as np
import torch

from activeslam.allocator import allocator_tuned, tune_allocator
from activeslam.errors import ConfigError
from activeslam.robustness.baselines import BASELINES, make_baseline
from activeslam.robustness.level_cache import LevelCache, level_key
from activeslam.robustness.monitor import UncertaintyMonitor
from activeslam.robustness.perturbations import DEFAULT_LEVELS, NOISES, make_perturbation
from activeslam.robustness.statistics import auroc, summarize

__all__ = ["EvalConfig", "evaluate", "eval_seed", "level_label", "run_level"]

_NOISE_SALT = 0x0015E


@dataclass(frozen=True)
class EvalConfig:
    """An evaluation sweep of one agent under one kind of perturbation."""

    noise: str = "gaussian"
    """``none``, ``gaussian``, ``fgsm``, ``pgd`` or ``stealth`` (PGD that keeps the variance low)."""
    levels: tuple[float, ...] | None = None
    """sigma / eps values [m]; None: the thesis's list for ``noise`` (DEFAULT_LEVELS)."""
    epochs: int = 200
    """Epoch samples per level (thesis: 200)."""
    epoch_steps: int = 1500
    """Steps per robot-epoch (thesis: 1500)."""
    robots: int = 16
    """Robot-epochs run in parallel in one vector env."""
    seed: int = 0
    """Seed of env resets, noise and baselines' randomness."""
    mode: str = "greedy"
    """``greedy`` (argmax mu, the default) or ``override`` (thesis's uncertainty-aware override)."""
    threshold: float | None = 0.3
    """Override threshold tau (thesis code 0.3); None: the monitor's clean-calibrated threshold."""
    clip_min: float | None = None
    """None: perturbed depth is not clipped (thesis code); 0.0: clipped at 0 m."""
    include_clean: bool = True
    """Also run the clean level (needed by the monitor and as the reference)."""
    monitor_percentile: float = 99.0
    """Clean-frame variance percentile of the warning threshold (99: 1% false alarms)."""
    pgd_steps: int = 10
    """PGD / stealth steps."""
    pgd_step_size: float | None = None
    """PGD step alpha [m]; None: 2.5 eps / steps."""
    stealth_penalty: float = 10.0
    """Weight of the log-variance excess in the stealth attack."""
    world: str | None = None
    """World; None: the checkpoint's training world (circuit2 for baselines)."""
    env: dict = field(default_factory=dict)
    """Extra env keyword arguments (``activeslam.envs.EnvConfig``)."""
    threads: int = 1
    """torch threads per process (also in workers, so serial == parallel)."""

    def __post_init__(self) -> None:
        if self.noise not in NOISES:
            raise ConfigError(f"noise {self.noise!r}: expected one of {list(NOISES)}")
        if self.mode not in ("greedy", "override"):
            raise ConfigError(f"mode {self.mode!r}: expected greedy or override")
        if self.epochs < 1 or self.epoch_steps < 1 or self.robots < 1:
            raise ConfigError("epochs, epoch_steps and robots must be >= 1")

    @property
    def level_list(self) -> tuple[float, ...]:
        levels = DEFAULT_LEVELS[self.noise] if self.levels is None else tuple(self.levels)
        for v in levels:
            if not (math.isfinite(v) and v >= 0):
                raise ConfigError(f"noise levels must be finite and >= 0, got {v}")
        return tuple(float(v) for v in levels)


def level_label(noise: str, level: float) -> str:
    """``clean`` or ``gaussian:0.1``-style label of a level."""
    return "clean" if noise == "none" else f"{noise}:{level:g}"


def eval_seed(seed: int, noise: str, level: float, epoch: int) -> int:
    """Env reset seed of robot-epoch ``epoch`` at a level (depends on nothing else)."""
    key = zlib.crc32(level_label(noise, level).encode())
    return int(np.random.SeedSequence([seed, key, epoch]).generate_state(1)[0] % (2**31 - 1))


def warning_signals(pred, variances: torch.Tensor | None = None) -> dict[str, np.ndarray]:
    """Per-frame candidates for a warning signal from one forward pass (B frames):
    ``entropy`` H(mu) = -sum_a mu_a log mu_a of the mean probabilities (any actor, the
    non-Bayesian reference) and, for a Bayesian prediction, ``trace`` tr Sigma.

    ``variances``: the (B, A) diagonal of Sigma when the caller has it already
    (``Actor.action_variances(pred)``, which is what it defaults to)."""
    if variances is None:
        from activeslam.agents import Actor

        variances = Actor.action_variances(pred)
    mu = pred.mean.detach().double().clamp_min(1e-12)
    out = {"entropy": (-(mu * mu.log()).sum(-1)).numpy()}
    if variances is not None:
        out["trace"] = variances.detach().double().sum(-1).numpy()
    return out


# --------------------------------------------------------------- the agent
def _load_agent(checkpoint):
    """(kind, policy): an Actor from a checkpoint dir, or a baseline by name."""
    if isinstance(checkpoint, str) and checkpoint in BASELINES:
        return "baseline", make_baseline(checkpoint)
    if isinstance(checkpoint, torch.nn.Module):
        return checkpoint.kind, checkpoint
    from activeslam.agents import load_actor

    actor = load_actor(checkpoint)
    return actor.kind, actor


def _checkpoint_world(checkpoint) -> str:
    if isinstance(checkpoint, str | Path) and str(checkpoint) not in BASELINES:
        meta = Path(checkpoint) / "meta.json"
        if meta.exists():
            return json.loads(meta.read_text())["config"].get("world", "circuit2")
    return "circuit2"


# ------------------------------------------------------------ one level
def run_level(
    checkpoint, cfg: EvalConfig, noise: str, level: float, threshold: float | None = None
) -> dict[str, Any]:
    """Evaluate one level; returns per-epoch records, frame variances and a trajectory."""
    from activeslam.envs import ActiveSLAMVectorEnv
    from activeslam.envs.wrappers import snr_db

    torch.set_num_threads(cfg.threads)
    kind, agent = _load_agent(checkpoint)
    mode = cfg.mode if kind != "baseline" else "greedy"
    tau = cfg.threshold if threshold is None else threshold
    if mode == "override" and tau is None:
        raise ConfigError("override mode needs a threshold (or calibration on the clean level)")
    pert = make_perturbation(
        noise,
        level,
        clip_min=cfg.clip_min,
        **(
            {"steps": cfg.pgd_steps, "step_size": cfg.pgd_step_size}
            if noise in ("pgd", "stealth")
            else {}
        ),
        **({"penalty": cfg.stealth_penalty} if noise == "stealth" else {}),
    )
    world = cfg.world or _checkpoint_world(checkpoint)
    env_kwargs = dict(cfg.env)
    env_kwargs.setdefault("world", world)
    env_kwargs["max_episode_steps"] = cfg.epoch_steps
    label = level_label(noise, level)
    records: list[dict[str, Any]] = []
    frame_var: list[np.ndarray] = []
    frame_epoch: list[np.ndarray] = []
    frame_sig: dict[str, list[np.ndarray]] = {}
    trajectory: dict[str, Any] = {}
    envs: dict[int, Any] = {}
    t0 = time.perf_counter()
    n_steps = 0
    for start in range(0, cfg.epochs, cfg.robots):
        ids = list(range(start, min(start + cfg.robots, cfg.epochs)))
        m = len(ids)
        if m not in envs:
            envs[m] = ActiveSLAMVectorEnv(m, **env_kwargs)
        env = envs[m]
        seeds = [eval_seed(cfg.seed, noise, level, e) for e in ids]
        rngs = [np.random.default_rng([s, _NOISE_SALT]) for s in seeds]
        obs, _ = env.reset(seed=seeds)
        if kind == "baseline":
            agent.begin(seeds)
        valid = np.ones(m, dtype=bool)
        ret = np.zeros(m)
        coll = np.zeros(m, dtype=np.int64)
        cover = np.zeros(m)
        var_sum = np.zeros(m)
        snr_sum = np.zeros(m)
        snr_n = np.zeros(m, dtype=np.int64)
        overrides = np.zeros(m, dtype=np.int64)
        frames = np.zeros(m, dtype=np.int64)
        var_steps = np.zeros((cfg.epoch_steps, m), dtype=np.float32)
        valid_steps = np.zeros((cfg.epoch_steps, m), dtype=bool)
        sig_steps: dict[str, np.ndarray] = {}
        record = start == 0
        poses, collided_at, sample = [], [], None
        for t in range(cfg.epoch_steps):
            if kind == "baseline":
                actions = agent.act(env, valid)
                var_pred = np.zeros(m)
                snr = np.full(m, math.inf)
                over = np.zeros(m, dtype=bool)
            else:
                x = torch.from_numpy(np.ascontiguousarray(obs, dtype=np.float32))
                x_adv, n = pert(agent, x, rngs)
                with torch.no_grad():
                    pred = agent(x_adv)
                    choice = agent.choose(pred, mode, None, tau if tau is not None else 0.3)
                    v_all = agent.action_variances(pred)
                    if v_all is None:
                        var_pred = np.zeros(m)
                    else:
                        a_hat = pred.mean.argmax(-1, keepdim=True)
                        var_pred = v_all.gather(-1, a_hat).squeeze(-1).double().numpy()
                    for name, value in warning_signals(pred, v_all).items():
                        if name not in sig_steps:
                            sig_steps[name] = np.zeros((cfg.epoch_steps, m), dtype=np.float32)
                        sig_steps[name][t] = value
                actions = choice.actions.numpy()
                over = choice.overridden.numpy()
                snr = np.asarray(snr_db(x.numpy(), n.numpy(), axis=(1, 2, 3)), dtype=np.float64)
                if record and sample is None and t == min(10, cfg.epoch_steps - 1):
                    sample = {"clean": x[0, 0].numpy().copy(), "seen": x_adv[0, 0].numpy().copy()}
            obs, rewards, term, trunc, info = env.step(actions)
            n_steps += m
            ret += np.where(valid, rewards, 0.0)
            coll += (term & valid).astype(np.int64)
            cover = np.maximum(cover, np.where(valid, np.asarray(info["coverage"], float), 0.0))
            var_sum += np.where(valid, var_pred, 0.0)
            finite = valid & np.isfinite(snr)
            snr_sum += np.where(finite, snr, 0.0)
            snr_n += finite
            overrides += (over & valid).astype(np.int64)
            frames += valid
            var_steps[t] = var_pred
            valid_steps[t] = valid
            if record:
                poses.append(np.asarray(info["pose"][0], dtype=np.float64).copy())
                if term[0] and valid[0]:
                    collided_at.append(t)
            valid = ~(term | trunc)
        if record:
            occ = env.slams[0].occupancy_map()
            trajectory = {
                "label": label,
                "epoch": 0,
                "poses": np.asarray(poses),
                "collisions": np.asarray(collided_at, dtype=np.int64),
                "map_data": occ.data,
                "map_origin": np.asarray(occ.origin),
                "map_resolution": float(occ.resolution),
                "frame_clean": None if sample is None else sample["clean"],
                "frame_seen": None if sample is None else sample["seen"],
            }
        for j, e in enumerate(ids):
            vj = var_steps[valid_steps[:, j], j]
            frame_var.append(vj)
            frame_epoch.append(np.full(vj.size, e, dtype=np.int32))
            for name, steps in sig_steps.items():
                frame_sig.setdefault(name, []).append(steps[valid_steps[:, j], j])
            records.append(
                {
                    "label": label,
                    "noise": noise,
                    "level": float(level),
                    "epoch": e,
                    "env_seed": seeds[j],
                    "return": float(ret[j]),
                    "collisions": int(coll[j]),
                    "coverage": float(cover[j]),
                    "variance": float(var_sum[j] / max(frames[j], 1)),
                    "snr_db": float(snr_sum[j] / snr_n[j]) if snr_n[j] else None,
                    "overrides": int(overrides[j]),
                    "frames": int(frames[j]),
                }
            )
    for env in envs.values():
        env.close()
    wall = time.perf_counter() - t0
    return {
        "label": label,
        "noise": noise,
        "level": float(level),
        "kind": kind,
        "mode": mode,
        "threshold": tau,
        "records": records,
        "frame_variance": np.concatenate(frame_var) if frame_var else np.zeros(0, np.float32),
        "frame_epoch": np.concatenate(frame_epoch) if frame_epoch else np.zeros(0, np.int32),
        "frame_signals": {k: np.concatenate(v) for k, v in frame_sig.items()},
        "trajectory": trajectory,
        "timing": {"seconds": wall, "env_steps": n_steps, "steps_per_s": n_steps / max(wall, 1e-9)},
    }


def _init_worker(tuned: bool) -> None:
    """A spawned worker takes the parent's allocator setting (activeslam/allocator.py)."""
    if tuned:
        tune_allocator()


def _run_level_job(args):
    return run_level(*args)


def _map_levels(
    jobs: list[tuple], workers: int, cache: LevelCache | None = None, names=None
) -> list[dict[str, Any]]:
    """Run the levels (in ``workers`` processes), in job order. With a ``cache``, a level
    stored under the same key is loaded instead, and each new one is stored as it ends
    (under ``names``, default :func:`_level_name`); if a level fails, the others finish
    and are stored before the error is raised."""
    names = names or [_level_name(j) for j in jobs]
    results: list[dict[str, Any] | None] = [None] * len(jobs)
    keys = [level_key(j[0], j[1], j[2], j[3], j[4]) if cache else None for j in jobs]
    todo = []
    for i in range(len(jobs)):
        hit = cache.load(names[i], keys[i]) if cache else None
        if hit is not None:
            results[i] = hit
        else:
            todo.append(i)

    def done(i: int, res: dict[str, Any]) -> None:
        results[i] = res
        if cache:
            cache.store(names[i], keys[i], res)

    if workers <= 1 or len(todo) <= 1:
        for i in todo:
            done(i, run_level(*jobs[i]))
    else:
        with ProcessPoolExecutor(
            max_workers=min(workers, len(todo)),
            mp_context=get_context("spawn"),
            initializer=_init_worker,
            initargs=(allocator_tuned(),),
        ) as pool:
            futures = {pool.submit(_run_level_job, jobs[i]): i for i in todo}
            failure: BaseException | None = None
            for fut in as_completed(futures):
                try:
                    done(futures[fut], fut.result())
                except Exception as exc:  # keep (and store) the other levels, then raise
                    failure = failure or exc
            if failure is not None:
                raise failure
    return results  # type: ignore[return-value]


def _level_name(job: tuple) -> str:
    """Cache name of a level job: its label, prefixed by the mode when that is not greedy
    (an override sweep's greedy calibration level is stored as ``calibration_clean``)."""
    _, cfg, noise, level, _ = job
    label = level_label(noise, level)
    return label if cfg.mode == "greedy" else f"{cfg.mode}_{label}"


# ------------------------------------------------------------- the sweep
def _split_clean(res: dict[str, Any], v: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Clean frames (of the variance, or of the per-frame array ``v``) for calibration
    (even epochs) and held out (odd epochs)."""
    e = res["frame_epoch"]
    v = res["frame_variance"] if v is None else v
    if np.unique(e).size >= 2:
        return v[e % 2 == 0], v[e % 2 == 1]
    return v[0::2], v[1::2]


def _signal_aurocs(clean: dict[str, Any], res: dict[str, Any]) -> dict[str, float]:
    """AUROC of each of :func:`warning_signals`: held-out clean frames vs the level's
    frames (the clean level against its own held-out frames: 0.5). The variance's own
    AUROC is the monitor's (``evaluate`` adds it as ``variance``)."""
    out = {}
    level_signals = res.get("frame_signals") or {}
    for name, v_clean in (clean.get("frame_signals") or {}).items():
        if name in level_signals:
            _, held = _split_clean(clean, v_clean)
            out[name] = auroc(held, held if res["noise"] == "none" else level_signals[name])
    return out


def _summary(res: dict[str, Any], seed: int) -> dict[str, Any]:
    recs = res["records"]
    snr = [r["snr_db"] for r in recs if r["snr_db"] is not None]
    fv = res["frame_variance"]
    frames = sum(r["frames"] for r in recs)
    return {
        "label": res["label"],
        "noise": res["noise"],
        "level": res["level"],
        "mode": res["mode"],
        "threshold": res["threshold"],
        "return": summarize([r["return"] for r in recs], seed),
        "collisions": summarize([r["collisions"] for r in recs], seed),
        "coverage": summarize([r["coverage"] for r in recs], seed),
        "variance": float(fv.mean()) if fv.size else None,
        "variance_epochs": summarize([r["variance"] for r in recs], seed),
        "snr_db": float(np.mean(snr)) if snr else None,
        "override_rate": sum(r["overrides"] for r in recs) / max(frames, 1),
        "frames": frames,
        "timing": res["timing"],
    }


def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.floating | np.integer):
        return _jsonable(x.item())
    return x


def evaluate(
    checkpoint, config: EvalConfig, out: str | Path | None = None, *, workers: int = 1
) -> dict[str, Any]:
    """Run the sweep; with ``out``, write ``metrics.json``, ``epochs.csv``/``.json`` and arrays.

    ``checkpoint``: a training checkpoint dir, an :class:`~activeslam.agents.Actor`
    (``workers=1`` only), or a baseline name (``random``, ``forward``, ``frontier``:
    evaluated clean only).
    """
    cfg = config
    is_baseline = isinstance(checkpoint, str) and checkpoint in BASELINES
    if isinstance(checkpoint, torch.nn.Module) and workers > 1:
        raise ConfigError("an in-memory actor cannot be sent to workers; pass its checkpoint dir")
    if not is_baseline and not isinstance(checkpoint, torch.nn.Module):
        if not (Path(checkpoint) / "meta.json").exists():
            raise ConfigError(
                f"--checkpoint {checkpoint}: no meta.json (expected a checkpoint dir or one of "
                f"{list(BASELINES)})"
            )
    t0 = time.perf_counter()
    threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)
    try:
        levels = [] if is_baseline or cfg.noise == "none" else list(cfg.level_list)
        noise = "none" if is_baseline else cfg.noise
        calibrated = cfg.mode == "override" and cfg.threshold is None and not is_baseline
        results: list[dict[str, Any]] = []
        threshold = None
        monitor = UncertaintyMonitor(cfg.monitor_percentile)
        calib = None
        cache = None
        if out is not None and not isinstance(checkpoint, torch.nn.Module):
            cache = LevelCache(Path(out) / "levels")
        if calibrated:
            greedy = _replace(cfg, mode="greedy")
            calib_job = (checkpoint, greedy, "none", 0.0, None)
            calib = _map_levels([calib_job], 1, cache, names=["calibration_clean"])[0]
            fit, _ = _split_clean(calib)
            threshold = monitor.fit(fit).threshold
        jobs = []
        if cfg.include_clean or not levels:
            jobs.append((checkpoint, cfg, "none", 0.0, threshold))
        jobs += [(checkpoint, cfg, noise, lv, threshold) for lv in levels]
        results = _map_levels(jobs, workers, cache)
    finally:
        torch.set_num_threads(threads)
    kind = results[0]["kind"]
    clean = calib or next((r for r in results if r["noise"] == "none"), None)
    summaries = [_summary(r, cfg.seed) for r in results]
    if clean is not None and kind in ("bayes", "det"):
        for s, r in zip(summaries, results, strict=True):
            s["signal_auroc"] = _signal_aurocs(clean, r)
    monitor_info = None
    if kind == "bayes" and clean is not None:
        fit, held = _split_clean(clean)
        if not monitor.fitted:
            monitor.fit(fit)
        monitor_info = {"percentile": cfg.monitor_percentile, "threshold": monitor.threshold,
                        "calibrated_on": clean["label"] + " (even epochs)",
                        "held_out": clean["label"] + " (odd epochs)"}  # fmt: skip
        for s, r in zip(summaries, results, strict=True):
            # the clean level against its own held-out frames: AUROC 0.5, detection = false alarms
            s["monitor"] = monitor.assess(
                held, held if r["noise"] == "none" else r["frame_variance"]
            )
            s["signal_auroc"] = {"variance": s["monitor"]["auroc"], **s["signal_auroc"]}
    metrics = {
        "kind": "activeslam-evaluate",
        "agent": kind if kind != "baseline" else checkpoint,
        "agent_kind": kind,
        "checkpoint": str(checkpoint) if not isinstance(checkpoint, torch.nn.Module) else None,
        "world": cfg.world or _checkpoint_world(checkpoint),
        "noise": noise,
        "seed": cfg.seed,
        "config": asdict(cfg),
        "override_threshold": threshold if calibrated else cfg.threshold,
        "snr_definition": "per frame 10 log10(sum x^2 / sum n^2) of the perturbation added, "
        "averaged in dB over the frames an action was taken on (infinite SNR frames excluded)",
        "monitor": monitor_info,
        "levels": summaries,
        "wall_seconds": time.perf_counter() - t0,
    }
    metrics = _jsonable(metrics)
    if out is not None:
        _write(Path(out), metrics, results)
    metrics["_results"] = results
    return metrics


def _replace(cfg: EvalConfig, **kw) -> EvalConfig:
    from dataclasses import replace

    return replace(cfg, **kw)


def _write(out: Path, metrics: dict[str, Any], results: list[dict[str, Any]]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    records = [r for res in results for r in res["records"]]
    (out / "epochs.json").write_text(json.dumps(_jsonable(records)))
    with open(out / "epochs.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(records[0]))
        w.writeheader()
        w.writerows(records)
    np.savez_compressed(
        out / "frames.npz",
        **{f"variance/{r['label']}": r["frame_variance"] for r in results},
        **{f"epoch/{r['label']}": r["frame_epoch"] for r in results},
        **{
            f"{name}/{r['label']}": v
            for r in results
            for name, v in (r.get("frame_signals") or {}).items()
        },
    )
    tdir = out / "trajectories"
    tdir.mkdir(exist_ok=True)
    for r in results:
        tr = r["trajectory"]
        if tr:
            arrays = {k: v for k, v in tr.items() if isinstance(v, np.ndarray)}
            meta = {k: v for k, v in tr.items() if not isinstance(v, np.ndarray) and v is not None}
            np.savez_compressed(tdir / f"{r['label'].replace(':', '_')}.npz", **arrays)
            (tdir / f"{r['label'].replace(':', '_')}.json").write_text(json.dumps(meta))
