"""The settings' JSON schema: the type fragments both settings modules build their keys from,
and the keys of ADHDP systems (the off-policy systems' are in
:mod:`critic_landscape.settings.offpolicy`; :mod:`critic_landscape.settings.adhdp` joins them)."""

from __future__ import annotations

from typing import Any

NUMBER = {"type": "number"}
POSITIVE = {"type": "number", "exclusiveMinimum": 0}
NON_NEGATIVE = {"type": "number", "minimum": 0}
POSITIVE_INTEGER = {"type": "integer", "minimum": 1}
NON_NEGATIVE_INTEGER = {"type": "integer", "minimum": 0}
BOOLEAN = {"type": "boolean"}

MODELS = ("cartpole", "spacecraft")
CRITIC_UPDATES = ("si2001", "residual", "td0")

# The keys of ADHDP systems and the shared ones; critic_landscape.settings.adhdp adds the off-policy
# systems' (settings.offpolicy). Descriptions double as the settings reference (docs/settings.md
# is generated from them).
ADHDP_PROPERTIES: dict[str, dict[str, Any]] = {
    "model": {"enum": list(MODELS), "description": "Dynamics: cartpole or spacecraft."},
    "preset": {
        "enum": ["paper", "si_wang"],
        "description": "Named group of settings applied over the model defaults.",
    },
    "episodes": {**POSITIVE_INTEGER, "description": "Number of training episodes (trials)."},
    "max_steps": {
        **POSITIVE_INTEGER,
        "description": "Steps per episode; an episode surviving this long is a success.",
    },
    "dt": {**POSITIVE, "description": "Integration step [s] (RK4)."},
    "gamma": {
        "type": "number",
        "exclusiveMinimum": 0,
        "maximum": 1,
        "description": "Discount factor.",
    },
    "mid_episode": {
        "type": ["integer", "null"],
        "minimum": 1,
        "description": "Mid-training snapshot episode (1-based); null: episodes // 2 (the paper's 50 of 100 and 150 of 300).",
    },
    "snapshot_episodes": {
        "type": "array",
        "items": POSITIVE_INTEGER,
        "description": "Extra episodes whose every step is recorded (1-based).",
    },
    "record_every": {
        **NON_NEGATIVE_INTEGER,
        "description": "Also record every step of every k-th episode (k, 2k, ...), e.g. for the landscape evolution; 0: off.",
    },
    "critic_hidden": {**POSITIVE_INTEGER, "description": "Critic hidden units."},
    "actor_hidden": {**POSITIVE_INTEGER, "description": "Actor hidden units."},
    "bias": {**BOOLEAN, "description": "Whether the networks have biases."},
    "activation": {
        "enum": ["bipolar", "tanh"],
        "description": "Hidden (and actor output) activation: bipolar = tanh(q/2), or tanh.",
    },
    "init": {
        "enum": ["uniform", "torch_default"],
        "description": "Weight initialization: U(-init_range, init_range) or nn.Linear's default.",
    },
    "init_range": {**POSITIVE, "description": "Half-width of the uniform initialization."},
    "lr_critic": {**POSITIVE, "description": "Critic learning rate l_c."},
    "lr_actor": {**POSITIVE, "description": "Actor learning rate l_a."},
    "critic_epochs": {
        **POSITIVE_INTEGER,
        "description": "Critic inner updates per step (at most, with a tolerance).",
    },
    "actor_epochs": {
        **POSITIVE_INTEGER,
        "description": "Actor inner updates per step (at most, with a tolerance).",
    },
    "critic_tolerance": {
        **NON_NEGATIVE,
        "description": "Stop critic cycles once E_c <= this (0: run all epochs).",
    },
    "actor_tolerance": {
        **NON_NEGATIVE,
        "description": "Stop actor cycles once E_a <= this (0: run all epochs).",
    },
    "lr_schedule": {
        "enum": ["constant", "si_wang"],
        "description": "constant rates, or Si & Wang's per-trial decaying rates.",
    },
    "lr_start": {**POSITIVE, "description": "si_wang schedule: rate at the start of each trial."},
    "lr_decay": {
        **NON_NEGATIVE,
        "description": "si_wang schedule: amount subtracted every lr_decay_every steps.",
    },
    "lr_decay_every": {
        **POSITIVE_INTEGER,
        "description": "si_wang schedule: steps between decrements.",
    },
    "lr_floor": {
        **POSITIVE,
        "description": "si_wang schedule: rate used once it falls below lr_floor_below.",
    },
    "lr_floor_below": {**POSITIVE, "description": "si_wang schedule: threshold for the floor."},
    "critic_lr_growth": {
        **POSITIVE,
        "description": "Factor applied to the critic rate every critic_lr_growth_every episodes.",
    },
    "critic_lr_growth_every": {
        **POSITIVE_INTEGER,
        "description": "Episodes between critic rate growth steps.",
    },
    "critic_lr_cap": {
        **POSITIVE,
        "description": "Cap on the critic rate, as a multiple of lr_critic.",
    },
    "critic_rescale_max": {
        **NON_NEGATIVE,
        "description": "Divide a critic layer by its max|w| when that exceeds this (0: off).",
    },
    "critic_update": {
        "enum": list(CRITIC_UPDATES),
        "description": "Critic update form: si2001 (the appendix: gradient through J(t) only), residual (J(t-1) recomputed and differentiated too) or td0 (predict J(t-1), target r + gamma J(t) fixed); see docs/training.md.",
    },
    "target_critic_tau": {
        "type": "number",
        "minimum": 0,
        "maximum": 1,
        "description": "Soft target critic: the bootstrapped term comes from w_targ <- tau w + (1 - tau) w_targ, updated once per step (0: off; si2001 and td0 only).",
    },
    "target_critic_every": {
        **NON_NEGATIVE_INTEGER,
        "description": "Hard target critic: copied from the critic every this many steps (0: off; si2001 and td0 only).",
    },
    "critic_grad_clip": {
        **NON_NEGATIVE,
        "description": "Clip each critic cycle's gradient to this norm, as torch.nn.utils.clip_grad_norm_ (0: off).",
    },
    "critic_weight_decay": {
        **NON_NEGATIVE,
        "description": "L2 weight decay lambda of the critic cycles, as SGD(weight_decay=lambda).",
    },
    "actor_grad_clip": {
        **NON_NEGATIVE,
        "description": "Clip each actor cycle's gradient to this norm (0: off).",
    },
    "actor_weight_decay": {
        **NON_NEGATIVE,
        "description": "L2 weight decay lambda of the actor cycles.",
    },
    "reinit_on_stall": {
        **BOOLEAN,
        "description": "Re-draw weights when the last six trials failed within 5 steps of each other.",
    },
    "stop_at_success": {**BOOLEAN, "description": "End the run at the first successful episode."},
    "weight_limit": {
        **POSITIVE,
        "description": "A weight beyond this magnitude (or NaN) flags the run as diverged.",
    },
    "force": {**POSITIVE, "description": "cart-pole: bang-bang force magnitude [N]."},
    "gravity": {
        **POSITIVE,
        "description": "cart-pole: gravitational acceleration [m/s^2] (positive; see docs).",
    },
    "cart_mass": {**POSITIVE, "description": "cart-pole: cart mass m_c [kg]."},
    "pole_mass": {**POSITIVE, "description": "cart-pole: pole mass m [kg]."},
    "half_length": {**POSITIVE, "description": "cart-pole: pole half-length l [m]."},
    "mu_cart": {**NON_NEGATIVE, "description": "cart-pole: cart friction coefficient."},
    "mu_pole": {**NON_NEGATIVE, "description": "cart-pole: pole friction coefficient."},
    "theta_limit_deg": {**POSITIVE, "description": "cart-pole: failure angle [deg]."},
    "x_limit": {**POSITIVE, "description": "cart-pole: failure cart position [m]."},
    "input_scale": {
        "type": "array",
        "items": POSITIVE,
        "minItems": 4,
        "maxItems": 6,
        "description": "Divisors of the state before it enters the actor and critic: cart-pole [rad, rad/s, m, m/s] (Si & Wang's scaling, 4 values); ADHDP spacecraft [theta1..3 (rad), omega1..3 (rad/s)] (6 values; ones, unscaled, by default: the paper states no scaling; e.g. 0.1 each brings the O(0.1) states to O(1)).",
    },
    "inertia": {
        "type": "array",
        "items": {"type": "array", "items": NUMBER, "minItems": 3, "maxItems": 3},
        "minItems": 3,
        "maxItems": 3,
        "description": "spacecraft: inertia matrix J [kg m^2].",
    },
    "initial_state": {
        "type": "array",
        "items": NUMBER,
        "minItems": 6,
        "maxItems": 6,
        "description": "spacecraft: initial [theta1..3 (rad), omega1..3 (rad/s)].",
    },
    "torque_scale": {**POSITIVE, "description": "spacecraft: actor output scale [N m]."},
    "theta_limit": {
        **POSITIVE,
        "description": "spacecraft: episode ends when any |theta_i| exceeds this [rad].",
    },
    "omega_limit": {
        **POSITIVE,
        "description": "spacecraft: episode ends when any |omega_i| exceeds this [rad/s].",
    },
    "state_weight": {
        **NON_NEGATIVE,
        "description": "spacecraft: P = state_weight * I in r = x'Px + u'Qu.",
    },
    "action_weight": {**NON_NEGATIVE, "description": "spacecraft: Q = action_weight * I."},
    "failure_reward": {
        "type": ["number", "null"],
        "description": "ADHDP spacecraft: r(t) at a state-limit failure step, in place of its stage cost (null: the stage cost, at most 0.06 at the limits; r is a cost the actor drives J towards 0 with, so a penalty is positive, e.g. 1). The episode ends there either way.",
    },
    "kp": {**NON_NEGATIVE, "description": "spacecraft PD baseline: Kp = kp * I [N m/rad]."},
    "kd": {**NON_NEGATIVE, "description": "spacecraft PD baseline: Kd = kd * I [N m s/rad]."},
    "eval_horizon": {
        **POSITIVE_INTEGER,
        "description": "Horizon H [steps] of the frozen-policy rollout for the normalized cost.",
    },
}
