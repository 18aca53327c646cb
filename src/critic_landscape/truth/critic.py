"""The critic beside the truth: J(x, u), dJ/du and the direction the actor's update moves u.

J and dJ/du come from the training kernel's closed forms (kernels.critic_forward,
kernels.critic_action_gradient), evaluated at the critic input [x / scale, u].

The actor's update (kernels.actor_cycles, every critic update form alike): e_a = J - U_c with
U_c = 0, E_a = e_a^2 / 2, w_a -= l_a e_a dJ/du du/dw_a. To first order that moves u by
-l_a G G' (J - U_c) dJ/du, G = du/dw_a (action_dim x actor_param), G G' positive semidefinite:
the actor's direction in u is d_a = -(J - U_c) dJ/du, exactly in sign for one control
(cart-pole) and within 90 degrees of the actual move for several (the spacecraft).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from critic_landscape.adhdp.kernels import (
    C_ACTION_DIM,
    C_CRITIC_HIDDEN,
    critic_action_gradient,
    critic_forward,
)

# The actor's desired objective (kernels.actor_cycles: e_a = J(t) - U_c, U_c = 0).
U_C = 0.0


@njit(cache=True)
def critic_values(wc, cfg, inputs):
    """(J (N,), dJ/du (N, action_dim)) of the critic weights wc at inputs (N, critic_input)."""
    n = inputs.shape[0]
    ad = int(cfg[C_ACTION_DIM])
    J = np.empty(n)
    dJdu = np.empty((n, ad))
    h = np.empty(int(cfg[C_CRITIC_HIDDEN]))
    d = np.empty(ad)
    for i in range(n):
        J[i] = critic_forward(wc, inputs[i].copy(), cfg, h)
        critic_action_gradient(wc, h, cfg, d)
        for k in range(ad):
            dJdu[i, k] = d[k]
    return J, dJdu


def actor_direction(J: np.ndarray, dJdu: np.ndarray, u_c: float = U_C) -> np.ndarray:
    """d_a = -(J - U_c) dJ/du (N, action_dim): the direction the actor's update moves u."""
    return -(np.asarray(J)[:, None] - u_c) * np.asarray(dJdu)
