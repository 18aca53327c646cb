"""A plain torch-autograd ADHDP: the reference of the compiled update.

:class:`TorchADHDP` is the readable reference of the update rule in :mod:`.kernels`: the same
sequencing (docs/design.md section 4; the update forms of docs/training.md), written one torch
operation at a time with autograd doing every derivative and torch's own ``clip_grad_norm_``
clipping the gradients (weight decay is SGD's: w -= lr (grad + lambda w)). Tests check the
compiled kernel against it to 1e-10; the training benchmark uses it as the baseline ("a
straightforward torch-autograd ADHDP step"). The networks come from :mod:`.setup`, as the
trainer's do.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from critic_landscape.adhdp.networks import load_vector, torch_module
from critic_landscape.adhdp.setup import actor_spec, critic_spec
from critic_landscape.envs.systems import (
    cartpole_failed,
    cartpole_reward,
    cartpole_step,
    initial_state,
    network_input_scale,
    spacecraft_failed,
    spacecraft_step,
    spacecraft_training_reward,
    system_params,
)


def learning_rates(
    settings: Mapping[str, Any], t: int, critic_factor: float
) -> tuple[float, float]:
    """(critic, actor) learning rates at step ``t`` (0-based) of an episode.

    Mirrors ``kernels.learning_rates``. ``si_wang``: lr_start, minus lr_decay every
    lr_decay_every steps, lr_floor once below lr_floor_below, for both networks; ``constant``:
    lr_critic and lr_actor. critic_factor: the per-episode critic growth factor.
    """
    if settings["lr_schedule"] == "si_wang":
        lr = settings["lr_start"] - settings["lr_decay"] * (t // settings["lr_decay_every"])
        if lr < settings["lr_floor_below"]:
            lr = settings["lr_floor"]
        return lr * critic_factor, lr
    return settings["lr_critic"] * critic_factor, settings["lr_actor"]


class TorchADHDP:
    """ADHDP with torch autograd, step by step; the reference of ``kernels.run_episode``.

    critic_weights, actor_weights: flat float64 vectors (networks layout). The modules are
    float64 so that the reference agrees with the compiled kernel to rounding.
    """

    def __init__(
        self, settings: Mapping[str, Any], critic_weights: np.ndarray, actor_weights: np.ndarray
    ) -> None:
        import torch

        self.torch = torch
        self.settings = dict(settings)
        self.model = settings["model"]
        self.critic_spec = critic_spec(settings)
        self.actor_spec = actor_spec(settings)
        # copies: load_vector's parameters alias the array they were loaded from
        self.critic = load_vector(torch_module(self.critic_spec), np.array(critic_weights))
        self.actor = load_vector(torch_module(self.actor_spec), np.array(actor_weights))
        # the target critic starts as the critic; used only when a target setting is on
        self.target = load_vector(torch_module(self.critic_spec), np.array(critic_weights))
        self.targeted = bool(settings["target_critic_tau"] > 0 or settings["target_critic_every"])
        self.form = settings["critic_update"]
        self.p = system_params(settings)
        self.scale = network_input_scale(settings)
        self.gamma = float(settings["gamma"])

    # -- weights ------------------------------------------------------------------------------
    def critic_weights(self) -> np.ndarray:
        return self.torch.nn.utils.parameters_to_vector(self.critic.parameters()).detach().numpy()

    def actor_weights(self) -> np.ndarray:
        return self.torch.nn.utils.parameters_to_vector(self.actor.parameters()).detach().numpy()

    def target_weights(self) -> np.ndarray:
        return self.torch.nn.utils.parameters_to_vector(self.target.parameters()).detach().numpy()

    def _tensor(self, x: np.ndarray):
        return self.torch.as_tensor(np.asarray(x, dtype=np.float64))

    # -- the pieces of one time step ----------------------------------------------------------
    def critic_error(self, x, x_prev, J_prev: float, r: float, y: float):
        """The signed critic error e_c of the update form (kernels module docstring, step 3).

        si2001: e_c = gamma J(x) - (J_prev - r), J_prev a number; residual: the same with
        J(x_prev) in the graph; td0: e_c = J(x_prev) - y, y a number.
        """
        if self.form == "td0":
            return self.critic(x_prev)[0] - y
        if self.form == "residual":
            return self.gamma * self.critic(x)[0] - (self.critic(x_prev)[0] - r)
        return self.gamma * self.critic(x)[0] - (J_prev - r)

    def critic_loss(self, x, x_prev, J_prev: float, r: float, y: float):
        """E_c = 1/2 e_c^2 of the update form (:meth:`critic_error`)."""
        e_c = self.critic_error(x, x_prev, J_prev, r, y)
        return 0.5 * e_c * e_c

    def actor_loss(self, xs):
        """E_a = 1/2 e_a^2, e_a = J(t) - U_c with U_c = 0, J through the critic of [xs, u(xs)]."""
        u = self.actor(xs)
        J = self.critic(self.torch.cat([xs, u]))[0]
        return 0.5 * J * J, J, u

    def _sgd(self, module, loss, lr: float, max_norm: float, decay: float) -> None:
        """w -= lr (grad + decay w), grad first clipped by torch's clip_grad_norm_ if max_norm
        > 0: the step of torch.optim.SGD(lr, weight_decay=decay) after the clip."""
        params = list(module.parameters())
        grads = self.torch.autograd.grad(loss, params)
        if max_norm > 0:
            for p, g in zip(params, grads, strict=True):
                p.grad = g
            self.torch.nn.utils.clip_grad_norm_(params, max_norm)
            grads = [p.grad for p in params]
        with self.torch.no_grad():
            for p, g in zip(params, grads, strict=True):
                p -= lr * (g + decay * p) if decay else lr * g

    def _rescale_critic(self) -> None:
        # Si & Wang: a critic layer (its weights and bias) whose max|w| exceeds the bound is
        # divided by that max.
        bound = float(self.settings["critic_rescale_max"])
        if bound <= 0:
            return
        with self.torch.no_grad():
            for layer in (self.critic[0], self.critic[2]):
                params = [layer.weight] + ([layer.bias] if layer.bias is not None else [])
                m = max(float(p.abs().max()) for p in params)
                if m > bound:
                    for p in params:
                        p /= m

    def _update_target(self, t_global: int) -> None:
        tau, every = self.settings["target_critic_tau"], self.settings["target_critic_every"]
        with self.torch.no_grad():
            for pt, p in zip(self.target.parameters(), self.critic.parameters(), strict=True):
                if tau > 0:
                    pt.copy_(tau * p + (1.0 - tau) * pt)
                elif every and (t_global + 1) % every == 0:
                    pt.copy_(p)

    def update(
        self,
        xs_new: np.ndarray,
        prev_input: np.ndarray,
        J_prev: float,
        r: float,
        failed: bool,
        lr_c: float,
        lr_a: float,
        t_global: int = 0,
    ) -> dict:
        """One ADHDP learning step on the scaled new state xs_new (state_dim,).

        Critic cycles on the fixed inputs x = [xs_new, u(xs_new)] (u from the actor before this
        step's actor cycles) and prev_input (the input of J(t-1)), then actor cycles, then J(t)
        and u(t) with the updated weights, then the target critic. Returns critic_input,
        critic_loss and td_error (E_c and the signed e_c at the first evaluation),
        critic_update_sq (|w_c after - w_c before|^2 over the critic cycles and the rescaling),
        dJ_du (first actor cycle), actor_weights (after the actor cycles), J_next, u_next,
        next_input.
        """
        torch = self.torch
        s = self.settings
        xs = self._tensor(xs_new)
        xp = self._tensor(prev_input)
        with torch.no_grad():
            u0 = self.actor(xs)
            x = torch.cat([xs, u0])
            boot = self.target if self.targeted else self.critic
            if self.form == "si2001" and self.targeted:
                J_prev = float(boot(xp)[0])
            # td0's target, fixed for the step; nothing is bootstrapped past a failure
            y = r if failed else r + self.gamma * float(boot(x)[0])
        loss0 = td0 = float("nan")
        wc_before = self.critic_weights().copy()
        for k in range(int(s["critic_epochs"])):
            e_c = self.critic_error(x, xp, J_prev, r, y)
            E_c = 0.5 * e_c * e_c
            if k == 0:
                loss0, td0 = float(E_c.detach()), float(e_c.detach())
            if float(E_c.detach()) <= s["critic_tolerance"]:
                break
            self._sgd(self.critic, E_c, lr_c, s["critic_grad_clip"], s["critic_weight_decay"])
        self._rescale_critic()
        update_sq = float(np.sum((self.critic_weights() - wc_before) ** 2))
        dJdu0 = None
        for k in range(int(s["actor_epochs"])):
            E_a, J, u = self.actor_loss(xs)
            if k == 0:
                (dJdu0,) = torch.autograd.grad(J, u, retain_graph=True)
            if float(E_a.detach()) <= s["actor_tolerance"]:
                break
            self._sgd(self.actor, E_a, lr_a, s["actor_grad_clip"], s["actor_weight_decay"])
        with torch.no_grad():
            u1 = self.actor(xs)
            x1 = torch.cat([xs, u1])
            J1 = float(self.critic(x1)[0])
        self._update_target(t_global)
        return {
            "critic_input": x.detach().numpy().copy(),
            "critic_loss": loss0,
            "td_error": td0,
            "critic_update_sq": update_sq,
            "dJ_du": dJdu0.detach().numpy().copy(),
            "actor_weights": self.actor_weights().copy(),
            "J_next": J1,
            "u_next": u1.numpy().copy(),
            "next_input": x1.numpy().copy(),
        }

    # -- the environment ----------------------------------------------------------------------
    def env_step(self, s: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, bool, float]:
        """New state, failure flag and r(t) after applying actor output u to state s."""
        if self.model == "cartpole":
            s_new = cartpole_step(s, float(u[0]), self.p)
            failed = bool(cartpole_failed(s_new, self.p))
            return s_new, failed, float(cartpole_reward(s_new, failed, self.p))
        M = float(self.settings["torque_scale"]) * np.asarray(u, dtype=np.float64)
        s_new = spacecraft_step(s, M, self.p)
        failed = bool(spacecraft_failed(s_new, self.p))
        return s_new, failed, float(spacecraft_training_reward(s_new, M, failed, self.p))

    def run_episode(
        self,
        critic_factor: float = 1.0,
        max_steps: int | None = None,
        s0: np.ndarray | None = None,
        t_global: int = 0,
    ) -> dict:
        """One training episode from s0 (default: the initial state), as the kernel runs it;
        t_global: steps run before it (the target critic's copy schedule counts them).

        Returns ``length``, ``failed`` and per-step lists ``state``, ``action``, ``reward``,
        ``critic_input``, ``prev_input``, ``critic_loss``, ``dJ_du``, ``td_error``,
        ``critic_update_sq``, ``actor_weights`` (the keys of :meth:`update`).
        """
        torch = self.torch
        n = int(max_steps if max_steps is not None else self.settings["max_steps"])
        s = np.array(initial_state(self.settings) if s0 is None else s0, dtype=np.float64)
        xs = self._tensor(s / self.scale)
        with torch.no_grad():
            u = self.actor(xs)
            prev_input = torch.cat([xs, u]).numpy().copy()
            J_prev = float(self.critic(torch.cat([xs, u]))[0])
        a = u.numpy().copy()
        log = {k: [] for k in ("state", "action", "reward", "critic_input", "prev_input")}
        stepwise = ("critic_loss", "dJ_du", "td_error", "critic_update_sq", "actor_weights")
        log.update({k: [] for k in stepwise})
        failed = False
        t = 0
        for t in range(n):
            lr_c, lr_a = learning_rates(self.settings, t, critic_factor)
            s_new, failed, r = self.env_step(s, a)
            out = self.update(
                s_new / self.scale, prev_input, J_prev, r, failed, lr_c, lr_a, t_global + t
            )
            for key, val in (("state", s), ("action", a), ("reward", r)):
                log[key].append(val)
            log["critic_input"].append(out["critic_input"])
            log["prev_input"].append(prev_input)
            for key in stepwise:
                log[key].append(out[key])
            if failed:
                break
            J_prev, prev_input, a, s = out["J_next"], out["next_input"], out["u_next"], s_new
        log["length"] = t + 1
        log["failed"] = failed
        return log
