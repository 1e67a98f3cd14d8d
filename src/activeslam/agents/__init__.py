"""The thesis's agents: Bayesian (VDP) and deterministic A2C, trainer, checkpoints.

See :class:`A2CTrainer` and ``docs/agents.md``.
"""

from activeslam.agents.actor import Actor
from activeslam.agents.checkpoint import load_checkpoint, save_checkpoint
from activeslam.agents.config import (
    A2CConfig,
    NetworkConfig,
    TrainConfig,
    preset,
    training_config,
)
from activeslam.agents.ensemble import EnsemblePolicy
from activeslam.agents.mc_dropout import MCDropoutPolicy
from activeslam.agents.policy import MODES, ActorPolicy, as_observation_tensor
from activeslam.agents.sample_signals import SAMPLE_SIGNALS, sample_signals
from activeslam.agents.trainer import (
    A2CTrainer,
    RunFinishedWarning,
    TrainingDivergedError,
    epoch_seed,
    load_actor,
    train,
)

__all__ = [
    "A2CConfig",
    "A2CTrainer",
    "MODES",
    "Actor",
    "ActorPolicy",
    "EnsemblePolicy",
    "MCDropoutPolicy",
    "NetworkConfig",
    "RunFinishedWarning",
    "SAMPLE_SIGNALS",
    "TrainConfig",
    "TrainingDivergedError",
    "epoch_seed",
    "load_actor",
    "load_checkpoint",
    "preset",
    "sample_signals",
    "training_config",
    "save_checkpoint",
    "train",
    "as_observation_tensor",
]
