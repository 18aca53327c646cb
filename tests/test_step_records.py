"""The per-step records of the recorded episodes: actor weights, signed TD error, critic change.

The kernel's step traces against a replay by hand (helpers.kernel_networks.adhdp_update on the
traced inputs) and
against the update forms' definitions; the run and record files that carry them. The torch
reference checks of the same records are in tests/test_adhdp_gradients.py.
"""

import json

import helpers.kernel_networks as kn
import numpy as np
import pytest

import critic_landscape.adhdp.kernels as kernels
from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.setup import actor_spec, critic_spec, init_weights
from critic_landscape.adhdp.training import (
    kernel_settings,
    record_episodes,
    train,
    write_records,
    write_run,
)
from critic_landscape.envs.systems import (
    ACTION_DIM,
    STATE_DIM,
    initial_state,
    network_input_scale,
    system_params,
)
from critic_landscape.files.contracts import RECORD_VARIABLES, RUN_REQUIRED
from critic_landscape.files.runs import open_records, open_run, read_run, with_records
from critic_landscape.settings.adhdp import resolve_settings

NEW = ("record_actor_weights", "record_td_error", "record_critic_update_sq")
DIMS = {
    "record_actor_weights": ("record", "actor_param"),
    "record_td_error": ("record",),
    "record_critic_update_sq": ("record",),
}
# The three update forms, and each with a target critic supplying the bootstrapped term.
FORMS = {
    "si2001": {"critic_update": "si2001"},
    "residual": {"critic_update": "residual"},
    "td0": {"critic_update": "td0"},
    "si2001 + target tau": {"critic_update": "si2001", "target_critic_tau": 0.1},
    "td0 + target every": {"critic_update": "td0", "target_critic_every": 4},
}


def _J(w, x, cfg):
    return kernels.critic_forward(w, x, cfg, np.empty(int(cfg[kernels.C_CRITIC_HIDDEN])))


def _form_error(st, cfg, wc, wt, x_c, x_p, J_prev, r, failed):
    """The spec's e of the run's form with the live critic wc (and target wt) before the step."""
    g = st["gamma"]
    targeted = st["target_critic_tau"] > 0 or st["target_critic_every"] > 0
    boot = wt if targeted else wc
    if st["critic_update"] == "si2001":
        j_prev = _J(wt, x_p, cfg) if targeted else J_prev
        return g * _J(wc, x_c, cfg) - (j_prev - r)
    if st["critic_update"] == "residual":
        return g * _J(wc, x_c, cfg) - _J(wc, x_p, cfg) + r
    return _J(wc, x_p, cfg) - (r if failed else r + g * _J(boot, x_c, cfg))


def _episode(st, wc, wa, wt, s0, factor, t_global):
    """One kernel episode into fresh buffers (wc, wa, wt updated in place)."""
    sd, ad = STATE_DIM[st["model"]], ACTION_DIM[st["model"]]
    buf = kernels.step_trace(st["max_steps"], sd, ad, wa.size)
    n, failed, status = kernels.run_episode(
        wc,
        wa,
        wt,
        kernel_settings(st),
        system_params(st),
        network_input_scale(st),
        s0,
        factor,
        t_global,
        buf,
    )
    return int(n), bool(failed), int(status), buf


REPLAY_CASES = [("cartpole", f) for f in FORMS.values()] + [
    # the rescaling (at 0.9, below the U(-1, 1) draw) is part of the step's critic change
    ("cartpole", {"critic_update": "si2001", "critic_rescale_max": 0.9}),
    ("cartpole", {"critic_update": "residual", "critic_grad_clip": 0.05}),
    ("spacecraft", {"critic_update": "residual", "max_steps": 40}),
    ("spacecraft", {"critic_update": "td0", "target_critic_tau": 0.05, "max_steps": 40}),
]


@pytest.mark.parametrize("system,over", REPLAY_CASES)
def test_records_equal_a_replay_of_adhdp_update(system, over):
    """Step adhdp_update by hand on the recorded inputs: each step's E_c = 1/2 e^2, e is the
    form's error of the live critic before the step, the recorded update norm is
    |w_after - w_before|^2 and the recorded actor weights are the step's."""
    st = resolve_settings(system, overrides={"max_steps": 120, **over})
    cfg = kernel_settings(st)
    rng = np.random.default_rng(11)
    wc = init_weights(critic_spec(st), st, rng)
    wa = init_weights(actor_spec(st), st, rng)
    wt = wc + rng.normal(scale=0.2, size=wc.size)  # a lagged target that differs
    factor, t_global = 1.1, 3
    n, failed, status, buf = _episode(st, wc.copy(), wa.copy(), wt.copy(), initial_state(st),
                                      factor, t_global)  # fmt: skip
    assert status == kernels.OK and n > 5
    scale = network_input_scale(st)
    sd, ad = STATE_DIM[st["model"]], ACTION_DIM[st["model"]]
    w_c, w_a, w_t = wc.copy(), wa.copy(), wt.copy()
    J_prev = _J(w_c, buf.prev_input[0], cfg)  # the episode's J(-1)
    rescaled = False
    for t in range(n):
        lr_c, lr_a = kernels.learning_rates(t, cfg, factor)
        r, f = float(buf.reward[t]), bool(buf.failed[t])
        x_c, x_next, dJdu = np.empty(sd + ad), np.empty(sd + ad), np.empty(ad)
        c_before, t_before = w_c.copy(), w_t.copy()
        E_c, e, dw2, J_next = kn.adhdp_update(
            w_c, w_a, w_t, buf.next_state[t] / scale, buf.prev_input[t], J_prev, r, f,
            lr_c, lr_a, t_global + t, cfg, x_c, x_next, dJdu,
        )  # fmt: skip
        np.testing.assert_allclose(x_c, buf.input[t], rtol=0, atol=1e-10)
        # E_c = 1/2 e^2 of the same number (e * e: numpy's scalar ** 2 is not exact)
        assert buf.loss[t] == 0.5 * buf.td_error[t] * buf.td_error[t]
        assert abs(buf.td_error[t] - e) < 1e-10
        want = _form_error(st, cfg, c_before, t_before, x_c, buf.prev_input[t], J_prev, r, f)
        assert abs(buf.td_error[t] - want) < 1e-10, t
        assert np.isclose(buf.update_sq[t], np.sum((w_c - c_before) ** 2), rtol=1e-9, atol=1e-18)
        np.testing.assert_allclose(buf.actor_weights[t], w_a, rtol=0, atol=1e-10)
        if st["critic_rescale_max"] > 0:
            rescaled |= np.abs(w_c).max() == 1.0  # a rescaled layer's max|w| is m / m
        J_prev = J_next
    # every step moved the critic (but the cart-pole's first under td0: its x_p = 0 without
    # biases, where J and dJ/dw vanish)
    assert np.all(buf.update_sq[1:n] > 0)
    if st["critic_rescale_max"] > 0:
        assert rescaled


def test_nonfinite_state_records_nan_and_the_current_actor():
    st = resolve_settings("cartpole", overrides={"max_steps": 50})
    rng = np.random.default_rng(2)
    wc = init_weights(critic_spec(st), st, rng)
    wa = init_weights(actor_spec(st), st, rng)
    wa0 = wa.copy()
    s0 = np.array([np.nan, 0.0, 0.0, 0.0])
    n, _, status, buf = _episode(st, wc, wa, wc.copy(), s0, 1.0, 0)
    assert (n, status) == (1, kernels.NONFINITE_STATE)
    assert np.isnan(buf.td_error[0]) and np.isnan(buf.update_sq[0]) and np.isnan(buf.loss[0])
    np.testing.assert_array_equal(buf.actor_weights[0], wa0)
    np.testing.assert_array_equal(wa, wa0)


@pytest.mark.parametrize(
    "field,bad",
    [
        ("actor_weights", lambda n: np.empty((49, n))),  # a row short
        ("actor_weights", lambda n: np.empty((50, n - 1))),  # a weight short
        ("state", lambda n: np.empty((50, 3))),
        ("td_error", lambda n: np.empty(49)),
        ("failed", lambda n: np.empty(50)),  # float, not bool
    ],
)
def test_short_or_wrong_step_traces_are_refused(field, bad):
    st = resolve_settings("cartpole", overrides={"max_steps": 50})
    rng = np.random.default_rng(2)
    wc = init_weights(critic_spec(st), st, rng)
    wa = init_weights(actor_spec(st), st, rng)
    trace = kernels.step_trace(50, 4, 1, wa.size)._replace(**{field: bad(wa.size)})
    args = (wc, wa, wc.copy(), kernel_settings(st), system_params(st), network_input_scale(st),
            initial_state(st), 1.0, 0)  # fmt: skip
    with pytest.raises(CriticLandscapeError, match=f"step trace '{field}'"):
        kernels.run_episode(*args, trace)


def _cartpole(**over):
    return resolve_settings("cartpole", overrides={"episodes": 4, "max_steps": 150, **over})


@pytest.mark.parametrize("form", list(FORMS))
def test_run_records_match_critic_loss_and_episode_end_weights(form):
    st = _cartpole(snapshot_episodes=[1, 2], **FORMS[form])
    ds = train(st, seed=1)
    recorded = json.loads(ds.attrs["recorded_episodes"])
    assert recorded == [1, 2, 4]
    cfg = kernel_settings(st)
    rec_ep = ds["record_episode"].values
    td = ds["record_td_error"].values
    upd = ds["record_critic_update_sq"].values
    actor = ds["record_actor_weights"].values
    assert td.dtype == upd.dtype == actor.dtype == np.float64
    assert actor.shape == (rec_ep.size, ds.sizes["actor_param"])
    loss, step_ep = ds["critic_loss"].values, ds["step_episode"].values
    for ep in recorded:
        rows = rec_ep == ep
        # 1/2 e^2 is the step's critic_loss (stored float32: the same double, rounded once)
        np.testing.assert_array_equal(
            (0.5 * td[rows] * td[rows]).astype(np.float32), loss[step_ep == ep]
        )
        # the last step's actor weights are the episode's end weights
        np.testing.assert_array_equal(actor[rows][-1], ds["actor_weights"].values[ep - 1])
        assert np.all(np.isfinite(upd[rows])) and np.all(upd[rows] >= 0) and upd[rows].max() > 0
    # the first step of the run, from the initial weights (the target critic starts equal)
    w0 = ds["critic_weights_initial"].values
    x_c, x_p = ds["record_critic_input"].values[0], ds["record_prev_critic_input"].values[0]
    r, f = float(ds["record_reward"].values[0]), bool(ds["record_failed"].values[0])
    want = _form_error(st, cfg, w0, w0, x_c, x_p, _J(w0, x_p, cfg), r, f)
    assert abs(td[0] - want) < 1e-12


def test_run_file_and_record_file_carry_the_step_records(tmp_path):
    plain = _cartpole(episodes=5, max_steps=120)
    run = train(plain, seed=3)
    reference = train({**plain, "snapshot_episodes": [2]}, seed=3)  # 2 recorded in training
    assert set(NEW) <= set(RUN_REQUIRED) and set(NEW) <= set(RECORD_VARIABLES)
    path = write_run(run, tmp_path / "run.nc")
    back = open_run(path)
    for name in NEW:
        assert back[name].dims == DIMS[name], name
        assert back[name].attrs["units"] == "1" and back[name].attrs["long_name"], name
        assert back[name].values.tobytes() == run[name].values.tobytes(), name
    assert "td0" in back["record_td_error"].attrs["comment"]
    assert back.sizes["actor_param"] == back.sizes["actor_param"] == run.sizes["actor_param"]

    rec = record_episodes(plain, 3, [2], run)
    write_records(rec, tmp_path / "rec.nc")
    rec_back = open_records(tmp_path / "rec.nc")
    for name in NEW:
        assert rec_back[name].dims == DIMS[name], name
        assert rec_back[name].attrs["long_name"] == back[name].attrs["long_name"], name
    merged = with_records(back, [rec_back])
    numpy_read = read_run(path, [tmp_path / "rec.nc"])  # the landscape job's reader
    for name in NEW:
        want = reference[name].values
        assert merged[name].values.tobytes() == want.tobytes(), name
        assert numpy_read.variables[name].dims == DIMS[name], name
        assert numpy_read[name].tobytes() == want.tobytes(), name

    empty = record_episodes(plain, 3, [5], run)  # recorded already: zero rows, right widths
    assert empty["record_actor_weights"].shape == (0, run.sizes["actor_param"])


@pytest.mark.parametrize("model", ["cartpole", "spacecraft"])
def test_warm_kernel_compiles_the_shape_its_runs_use(model):
    from critic_landscape.adhdp.kernels import network_shape
    from critic_landscape.adhdp.training import kernel_settings, warm_kernel

    settings = resolve_settings(model)
    info = warm_kernel(settings)
    assert info["model"] == model
    assert info["network_shape"] == [float(v) for v in network_shape(kernel_settings(settings))]
    # the workflow's kernel job builds its settings from the shape's keys alone
    keys = ("model", "critic_hidden", "actor_hidden", "bias", "activation")
    shape_only = resolve_settings("k", {"systems": {"k": {k: settings[k] for k in keys}}})
    assert warm_kernel(shape_only)["network_shape"] == info["network_shape"]
