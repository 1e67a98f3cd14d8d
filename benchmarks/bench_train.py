"""Training throughput of both agents and the projected wall time of a 300k-step run.

Targets on the 2-core machine (issue 6): Bayes <= 10 min, DET <= 5 min, Bayes/DET
time ratio <= 2.0 for 300k steps. Runs a short training of each agent (16 robots,
16-step rollouts, circuit2) in the ``thesis`` preset, or in the preset updated by
``--config`` (e.g. the shipped agents' ``src/activeslam/models/train_config.yaml``),
and prints a final JSON line.

``--variants rollout_graph=true`` also times that A2C setting; ``--repeats R`` runs
every (agent, variant) R times, interleaved, and reports medians, so ratios between
variants come from the same stretch of a noisy machine.

A peer (issue 21): Stable-Baselines3's ``A2C`` with the DET agent's networks as its
policy (:class:`DETFeatures` + :class:`DETHeads`: the same layers as our DET actor and
critic) on the same vector env through :class:`activeslam.envs.sb3.SB3VecEnv`, timed
in the same loop; the JSON line adds ``sb3_a2c_steps_per_s`` and
``det_sb3_speed_ratio`` (our DET trainer's steps/s over SB3's). ``--no-sb3`` skips it.
An untimed warm-up (one update of each) runs first (``--no-warmup``: none).

    python benchmarks/bench_train.py --steps 4096 --threads 1
    python benchmarks/bench_train.py --config src/activeslam/models/train_config.yaml \\
        --threads 1 --variants rollout_graph=true --repeats 3
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from dataclasses import replace

from activeslam.agents import preset, train
from activeslam.agents.config import A2CConfig, NetworkConfig, TrainConfig
from activeslam.allocator import add_allocator_option, apply_allocator_option
from activeslam.config import from_dict, to_dict, update_from_yaml


def _variant(spec: str) -> dict[str, object]:
    """``key=value,key=value`` of A2CConfig fields (values parsed as YAML scalars)."""
    import yaml

    out: dict[str, object] = {}
    for item in filter(None, spec.split(",")):
        key, _, value = item.partition("=")
        out[key.strip()] = yaml.safe_load(value)
    return out


# ---------------------------------------------------------------- the SB3 peer
def _sb3_classes():
    """The SB3 policy pieces of the DET agent (defined lazily: SB3 is a dev extra)."""
    import torch
    from stable_baselines3.common.policies import ActorCriticPolicy
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

    from activeslam.agents.actor import Actor
    from activeslam.agents.networks import ThesisCritic

    class DETFeatures(BaseFeaturesExtractor):
        """Both trunks of the DET agent, concatenated: the DET actor (``vdp.zoo``
        ``thesis_code_actor(deterministic=True)`` inside our ``Actor``, so its batch-norm
        mode applies) up to its flatten (128 features; its FC + softmax are SB3's
        ``action_net`` + categorical), and ``ThesisCritic.features`` (64)."""

        def __init__(self, observation_space, network: NetworkConfig):
            super().__init__(observation_space, features_dim=ACTOR_FEATURES + CRITIC_FEATURES)
            self.actor = Actor("det", network)
            del self.actor.net[-2:]  # VDPLinear(128, 3) + VDPSoftmax
            self.critic = ThesisCritic(network.dropout).features

        def forward(self, obs):
            return torch.cat([self.actor(obs).mean, self.critic(obs)], dim=1)

    class DETHeads(torch.nn.Module):
        """SB3's ``mlp_extractor`` slot: the actor latent is its 128 features as they are;
        the critic latent is ``ThesisCritic``'s dense 64-64-400-200 (ReLU) on its 64.
        SB3 adds ``action_net`` Linear(128, 3) and ``value_net`` Linear(200, 1): the DET
        actor's and the critic's last layers."""

        latent_dim_pi = ACTOR_FEATURES
        latent_dim_vf = 200

        def __init__(self, dropout: float):
            super().__init__()
            self.value = ThesisCritic(dropout).head[:-1]

        def forward(self, features):
            return self.forward_actor(features), self.forward_critic(features)

        def forward_actor(self, features):
            return features[:, :ACTOR_FEATURES]

        def forward_critic(self, features):
            return self.value(features[:, ACTOR_FEATURES:])

    class DETPolicy(ActorCriticPolicy):
        """``ActorCriticPolicy`` with :class:`DETFeatures` and :class:`DETHeads`."""

        def __init__(self, *args, network: NetworkConfig | None = None, **kwargs):
            self.network = network or NetworkConfig()
            kwargs.update(features_extractor_class=DETFeatures, net_arch=[], ortho_init=False,
                          features_extractor_kwargs={"network": self.network})  # fmt: skip
            super().__init__(*args, **kwargs)

        def _build_mlp_extractor(self) -> None:
            self.mlp_extractor = DETHeads(self.network.dropout)

    return DETPolicy


ACTOR_FEATURES = 128  # the DET actor's flatten (thesis_code_actor: 128 channels, 1x1)
CRITIC_FEATURES = 64  # ThesisCritic.features


def make_sb3_a2c(cfg: TrainConfig):
    """SB3 ``A2C`` with the DET networks on ``cfg``'s vector env (as ``A2CTrainer`` makes
    it: world, env options, ``max_episode_steps = epoch_steps``) through ``SB3VecEnv``;
    the A2C settings SB3 shares with ours (n_steps, gamma, coefficients, clipping)."""
    import torch
    from stable_baselines3 import A2C

    from activeslam.envs.sb3 import make_sb3_vec_env

    torch.set_num_threads(cfg.threads)
    env_kwargs = {"world": cfg.world, "max_episode_steps": cfg.epoch_steps, **cfg.env}
    venv = make_sb3_vec_env(cfg.a2c.n_envs, **env_kwargs)
    a2c = cfg.a2c
    model = A2C(_sb3_classes(), venv, n_steps=a2c.n_steps, gamma=a2c.gamma, gae_lambda=1.0,
                ent_coef=a2c.entropy_coef, vf_coef=a2c.value_coef,
                max_grad_norm=a2c.max_grad_norm, normalize_advantage=a2c.normalize_advantages,
                policy_kwargs={"network": cfg.network}, seed=cfg.seed, device="cpu")  # fmt: skip
    if a2c.channels_last:  # as A2CTrainer
        model.policy.to(memory_format=torch.channels_last)
    return model


def time_sb3_a2c(cfg: TrainConfig) -> float:
    """Env steps per second of SB3 A2C (construction included, as for ``train``)."""
    t0 = time.perf_counter()
    model = make_sb3_a2c(cfg)
    model.learn(total_timesteps=cfg.steps)
    wall = time.perf_counter() - t0
    model.env.close()
    return model.num_timesteps / wall


def _sb3_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("stable_baselines3") is not None


def _warm_up(args, sb3: bool) -> None:
    """One untimed update of each trainer: numba's cached kernels, the world and torch's
    first calls load here, so they do not count against whichever run comes first."""
    for agent in ("det", "bayes"):
        cfg = _train_config(agent, args, 1, {})
        cfg = replace(cfg, steps=cfg.a2c.n_envs * cfg.a2c.n_steps, epoch_steps=cfg.a2c.n_steps)
        with tempfile.TemporaryDirectory() as tmp:
            train(cfg, tmp)
        if sb3 and agent == "det":
            time_sb3_a2c(cfg)


def _train_config(agent: str, args, steps: int, change: dict) -> TrainConfig:
    """The preset (updated by ``--config``) at the benchmark's size."""
    cfg = preset("thesis", agent=agent)
    if args.config:  # the loop's agent wins over an ``agent:`` in the file
        cfg = replace(update_from_yaml(cfg, args.config), agent=agent)
    a2c = from_dict(A2CConfig, {**to_dict(cfg.a2c), "n_envs": args.n_envs, **change})
    return replace(
        cfg, steps=steps, epoch_steps=max(16, steps // args.n_envs), progress=False,
        tensorboard=False, threads=args.threads, a2c=a2c,
    )  # fmt: skip


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=8192, help="env steps per agent")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--n-envs", type=int, default=16)
    parser.add_argument("--config", help="YAML of TrainConfig fields applied to the preset")
    parser.add_argument(
        "--variants",
        nargs="*",
        default=[],
        help="extra A2C settings to time, e.g. rollout_graph=true",
    )
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--no-sb3", action="store_true", help="skip the SB3 A2C peer")
    parser.add_argument(
        "--no-warmup", action="store_true", help="time the first run's start-up costs too"
    )
    add_allocator_option(parser)
    args = parser.parse_args(argv)
    allocator = apply_allocator_option(args.allocator)
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    steps = 1024 if args.quick else args.steps
    result = {
        "benchmark": "train",
        "steps": steps,
        "threads": args.threads,
        "n_envs": args.n_envs,
        "config": args.config,
        "repeats": args.repeats,
        "allocator": allocator,
        "warmup": not args.no_warmup,
    }
    variants = {"base": {}} | {v: _variant(v) for v in args.variants}
    sb3 = not args.no_sb3 and _sb3_available()
    if not args.no_warmup:
        _warm_up(args, sb3)
    sps: dict[tuple[str, str], list[float]] = {}
    for _ in range(args.repeats):
        for agent in ("det", "bayes"):
            for name, change in variants.items():
                cfg = _train_config(agent, args, steps, change)
                with tempfile.TemporaryDirectory() as tmp:
                    t0 = time.perf_counter()
                    metrics = train(cfg, tmp)
                    wall = time.perf_counter() - t0
                sps.setdefault((agent, name), []).append(metrics["steps"] / wall)
                print(f"{agent} {name}: {metrics['steps'] / wall:.0f} steps/s")
        if sb3:  # the DET networks, base A2C settings
            sps.setdefault(("sb3_a2c", "base"), []).append(
                time_sb3_a2c(_train_config("det", args, steps, {}))
            )
            print(f"sb3_a2c base: {sps[('sb3_a2c', 'base')][-1]:.0f} steps/s")
    for (agent, name), values in sps.items():
        med = statistics.median(values)
        prefix = agent if name == "base" else f"{agent}[{name}]"
        result[f"{prefix}_steps_per_s"] = med
        result[f"{prefix}_projected_300k_min"] = 300_000 / med / 60
        print(f"{prefix}: median {med:.0f} steps/s -> 300k steps in {300_000 / med / 60:.1f} min")
    result["bayes_det_time_ratio"] = result["det_steps_per_s"] / result["bayes_steps_per_s"]
    if sb3:
        result["det_sb3_speed_ratio"] = result["det_steps_per_s"] / result["sb3_a2c_steps_per_s"]
    else:
        result["sb3_a2c_steps_per_s"] = None
    result["targets"] = {"bayes_300k_min": 10, "det_300k_min": 5, "ratio": 2.0}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
