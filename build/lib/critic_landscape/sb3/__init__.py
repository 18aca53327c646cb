"""stable-baselines3 off-policy agents (SAC, TD3, DDPG): the CriticRecorder callback that records
any such agent's critic trajectory and replay batches, and the trainer of ``algorithm: sac``
systems (docs/offpolicy.md). Importing this package imports stable-baselines3 and torch."""

from critic_landscape.sb3.recorder import CriticRecorder

__all__ = ["CriticRecorder"]
