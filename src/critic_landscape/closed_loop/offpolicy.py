"""The linearised loop of a stable-baselines3 agent's deterministic actor on the project's own
spacecraft environment (:class:`critic_landscape.envs.gym_envs.SpacecraftAttitudeEnv`): the
torque ``torque_scale * a(x / observation_scale)`` held over the environment's control period
(its ``substeps`` RK4 steps), linearised as the ADHDP actor's loop is (:func:`.measure.spacecraft_loop`);
the actor's Jacobian by torch autograd in float64. A library function: the ``closed-loop``
subcommand reads ADHDP run files only."""

from __future__ import annotations

from typing import Any

import numpy as np

from critic_landscape.closed_loop.measure import spacecraft_loop


def sb3_torque_law(actor: Any, env: Any):
    """(torque law x -> M [N m], its Jacobian x -> dM/dx (3, 6)) of an SB3 actor (SAC, TD3 or
    DDPG ``model.actor``, its deterministic action, in [-1, 1]) on ``env``'s observation and
    torque scales. The environment's observation clipping is left out: it acts only beyond 10x
    the state limits, far from any fixed point inside them."""
    import torch

    from critic_landscape.sb3.heads import deterministic_action

    deterministic = deterministic_action(actor)
    div = float(env.obs_divisor)
    ts = float(env.torque_scale)

    def action(x: torch.Tensor) -> torch.Tensor:
        return ts * deterministic((x / div)[None, :])[0]

    def law(x: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return action(torch.as_tensor(x, dtype=torch.float64)).numpy()

    def jac(x: np.ndarray) -> np.ndarray:
        xt = torch.as_tensor(x, dtype=torch.float64)
        return torch.autograd.functional.jacobian(action, xt).numpy()

    return law, jac


def sb3_spacecraft_loop(actor: Any, env: Any) -> dict[str, Any]:
    """:func:`.measure.spacecraft_loop` of an SB3 actor on the spacecraft environment ``env``:
    fixed point from the target, DF per control period (closed form and central differences),
    eigenvalues and spectral radius."""
    if getattr(env, "model", None) != "spacecraft":
        from critic_landscape import CriticLandscapeError

        raise CriticLandscapeError(
            "the SB3 loop is linearised on the spacecraft environment only (the cart-pole's "
            "Coulomb friction is not smooth at rest)"
        )
    law, jac = sb3_torque_law(actor, env)
    return spacecraft_loop(env.settings, law, jac, substeps=env.substeps)
