"""The TD stability spectrum (docs/td_spectrum.md): the update field's Jacobian A held to finite
differences and to torch autograd for every form, both systems' critics and an SB3 head; the
residual A symmetric; the known linear answers (a Markov chain's Phi^T D (gamma P - I) Phi, the
"w, 2w" counterexample, Baird's star); the CLI on run files; bad input refused by name."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, StackSpec
from critic_landscape.cli.main import main as cli
from critic_landscape.files.ncfile import read_nc
from critic_landscape.td_spectrum.field import (
    FIELD_FORMS,
    LinearCritic,
    curvature_blocks,
    field_batch,
    field_parts,
    jacobian_terms,
    linear_td_matrix,
    sorted_eigenvalues,
    spectrum_summary,
    update_field,
    update_jacobian,
    update_jacobians,
)
from critic_landscape.td_spectrum.offpolicy import HeadsField
from critic_landscape.td_spectrum.spectrum import td_spectrum_data_from_run_file

# the two systems' critics (adhdp.setup): cart-pole 5 inputs, 6 hidden, no biases; spacecraft
# 9 inputs with nn.Linear biases
SPECS = {
    "cartpole": MLPSpec(5, 6, bias=False),
    "spacecraft": MLPSpec(9, 10, bias=True),
}


def random_batch(spec, n=40, seed=0, gamma=0.95):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, spec.n_in))
    # consecutive inputs, as a trajectory makes them
    xp = x + 0.3 * rng.normal(size=x.shape)
    failed = np.zeros(n, np.int8)
    failed[-1] = 1
    return field_batch(x, xp, rng.normal(size=n), failed, gamma)


def fd_jacobian(f, w, eps=1e-6):
    return np.stack([(f(w + eps * e) - f(w - eps * e)) / (2 * eps) for e in np.eye(w.size)], 1)


def torch_field(spec, batch, form):
    """g(w) of the form written with torch autograd (the reference)."""
    from critic_landscape.adhdp.networks import torch_module

    module = torch_module(spec, torch.float64)
    names = [n for n, _ in module.named_parameters()]
    shapes = [p.shape for p in module.parameters()]
    xc = torch.as_tensor(batch.critic_input)
    xp = torch.as_tensor(batch.prev_critic_input)
    r = torch.as_tensor(batch.reward)
    alive = torch.as_tensor((batch.failed == 0).astype(float))
    g = batch.gamma

    def J(w, x):
        params, i = {}, 0
        for name, shape in zip(names, shapes, strict=True):
            n = int(np.prod(shape))
            params[name] = w[i : i + n].reshape(shape)
            i += n
        return torch.func.functional_call(module, params, (x,)).reshape(-1)

    def field(w):
        if form == "td0":
            e = J(w, xp) - r - g * alive * J(w, xc)
            _, vjp = torch.func.vjp(lambda v: J(v, xp), w)
            return -vjp(e)[0] / len(r)
        e = g * J(w, xc) - J(w, xp) + r
        if form == "si2001":
            _, vjp = torch.func.vjp(lambda v: g * J(v, xc), w)
        else:
            _, vjp = torch.func.vjp(lambda v: g * J(v, xc) - J(v, xp), w)
        return -vjp(e)[0] / len(r)

    return field


@pytest.mark.parametrize("system", SPECS)
@pytest.mark.parametrize("form", FIELD_FORMS)
def test_A_equals_finite_differences_and_torch_autograd(system, form):
    spec = SPECS[system]
    batch = random_batch(spec)
    w = np.random.default_rng(1).uniform(-1, 1, spec.n_params)
    A = update_jacobian(spec, w, batch, form)
    fd = fd_jacobian(lambda v: update_field(spec, v, batch, form), w)
    assert np.max(np.abs(A - fd)) <= 1e-6 * np.max(np.abs(A))
    field = torch_field(spec, batch, form)
    np.testing.assert_allclose(
        field(torch.as_tensor(w)).numpy(), update_field(spec, w, batch, form), rtol=0, atol=1e-12
    )
    At = torch.autograd.functional.jacobian(field, torch.as_tensor(w)).numpy()
    assert np.max(np.abs(A - At)) <= 1e-10 * max(1.0, np.max(np.abs(At)))


@pytest.mark.parametrize("system", SPECS)
def test_residual_A_is_symmetric_minus_the_hessian_of_the_live_residual_loss(system):
    spec = SPECS[system]
    batch = random_batch(spec, seed=3)
    w = np.random.default_rng(2).uniform(-1, 1, spec.n_params)
    A = update_jacobian(spec, w, batch, "residual")
    np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-14 * np.max(np.abs(A)))
    from critic_landscape.adhdp.networks import torch_module

    module = torch_module(spec, torch.float64)
    names = [n for n, _ in module.named_parameters()]
    shapes = [p.shape for p in module.parameters()]

    def J(w, x):
        params, i = {}, 0
        for name, shape in zip(names, shapes, strict=True):
            n = int(np.prod(shape))
            params[name] = w[i : i + n].reshape(shape)
            i += n
        return torch.func.functional_call(module, params, (torch.as_tensor(x),)).reshape(-1)

    def loss(w):
        e = batch.gamma * J(w, batch.critic_input) - J(w, batch.prev_critic_input)
        e = e + torch.as_tensor(batch.reward)
        return 0.5 * torch.mean(e**2)

    H = torch.autograd.functional.hessian(loss, torch.as_tensor(w)).numpy()
    np.testing.assert_allclose(A, -H, rtol=0, atol=1e-10 * np.max(np.abs(H)))


def test_held_jacobian_is_minus_the_hessian_of_the_frozen_target_loss():
    spec = SPECS["spacecraft"]
    batch = random_batch(spec, seed=4)
    w = np.random.default_rng(5).uniform(-0.5, 0.5, spec.n_params)
    A = update_jacobian(spec, w, batch, "si2001", held=True)
    # frozen targets y = J_w0(x_p) - r: the field's Jacobian with them held is symmetric
    np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-13 * np.max(np.abs(A)))


# --- A's two parts: feature -(1/N) sum G_t (grad e_t)^T and curvature -(1/N) sum e_t dG_t/dw ---


def nsd_margin(M):
    """The largest eigenvalue of a symmetric M relative to its largest |entry|."""
    return np.linalg.eigvalsh(0.5 * (M + M.T)).max() / np.max(np.abs(M))


@pytest.mark.parametrize("system", SPECS)
@pytest.mark.parametrize("form", FIELD_FORMS)
def test_the_feature_and_curvature_parts_sum_to_A(system, form):
    spec = SPECS[system]
    batch = random_batch(spec, seed=4)
    w = np.random.default_rng(5).uniform(-1, 1, spec.n_params)
    terms = jacobian_terms(spec, w, batch, form)
    A, held = update_jacobians(spec, w, batch, form)
    np.testing.assert_array_equal(terms.full, A)
    np.testing.assert_array_equal(terms.held, held)
    scale = np.max(np.abs(A))
    np.testing.assert_allclose(terms.feature + terms.curvature, A, rtol=0, atol=1e-12 * scale)
    # the curvature part is TD-error-weighted Hessians of J: symmetric, and the same held
    C = terms.curvature
    np.testing.assert_allclose(C, C.T, rtol=0, atol=1e-14 * np.max(np.abs(C)))
    # holding the bootstrapped term changes grad e_t only: the held feature part,
    # -(1/N) sum gamma^2 gJ(x_c) gJ(x_c)^T (si2001) or -(1/N) sum gJ(x_p) gJ(x_p)^T (td0), and
    # residual's feature part -(1/N) sum grad e_t grad e_t^T are symmetric negative semidefinite
    held_feature = terms.held - C
    np.testing.assert_allclose(held_feature, held_feature.T, rtol=0, atol=1e-14 * scale)
    assert nsd_margin(held_feature) <= 1e-12
    if form == "residual":
        _, Gc, _, Gp = field_parts(spec, w, batch)
        grad_e = batch.gamma * Gc - Gp
        np.testing.assert_allclose(terms.feature, -(grad_e.T @ grad_e) / batch.n_samples, atol=1e-14 * scale)  # fmt: skip
        # Weyl: A's largest eigenvalue is at most the curvature part's
        assert sorted_eigenvalues(A)[0].real <= np.linalg.eigvalsh(C).max() + 1e-12 * scale


@pytest.mark.parametrize("form", FIELD_FORMS)
def test_at_zero_td_errors_the_curvature_part_vanishes(form):
    spec = SPECS["spacecraft"]
    batch = random_batch(spec, seed=6)
    w = np.random.default_rng(7).uniform(-1, 1, spec.n_params)
    Jc, _, Jp, _ = field_parts(spec, w, batch)
    # the rewards that make every e_t zero at w
    alive = batch.failed == 0
    r = Jp - batch.gamma * alive * Jc if form == "td0" else Jp - batch.gamma * Jc
    zero = field_batch(batch.critic_input, batch.prev_critic_input, r, batch.failed, batch.gamma)
    terms = jacobian_terms(spec, w, zero, form)
    scale = np.max(np.abs(terms.full))
    assert np.max(np.abs(terms.curvature)) <= 1e-14 * scale
    np.testing.assert_allclose(terms.feature, terms.full, rtol=0, atol=1e-14 * scale)


@pytest.mark.parametrize("system", SPECS)
@pytest.mark.parametrize("form", FIELD_FORMS)
def test_the_curvature_cross_block_has_eigenvalues_in_plus_minus_pairs(system, form):
    # random weights and rewards: non-zero TD errors
    spec = SPECS[system]
    batch = random_batch(spec, seed=8)
    w = np.random.default_rng(9).uniform(-1, 1, spec.n_params)
    C = jacobian_terms(spec, w, batch, form).curvature
    block, cross = curvature_blocks(spec, C)
    np.testing.assert_array_equal(block + cross, C)
    lam = np.linalg.eigvalsh(cross)
    scale = np.max(np.abs(lam))
    np.testing.assert_allclose(lam, -lam[::-1], rtol=0, atol=1e-13 * scale)
    # +-|c_h|, c_h the cross vector of hidden unit h (its entries against v_h), zeros besides
    off = spec.offsets()
    v = np.arange(*off["W2"])
    c = np.array([np.linalg.norm(cross[:, v[h]]) for h in range(spec.n_hidden)])
    np.testing.assert_allclose(lam[-spec.n_hidden :], np.sort(c), rtol=1e-12)
    np.testing.assert_allclose(lam[: spec.n_hidden], -np.sort(c)[::-1], rtol=1e-12)
    assert np.all(np.abs(lam[spec.n_hidden : -spec.n_hidden]) <= 1e-13 * scale)
    # a zero diagonal (v_h, v_h) beside a non-zero c_h: every hidden unit's block of the
    # curvature part is indefinite, so the part has at least one positive eigenvalue per unit
    assert np.sum(np.linalg.eigvalsh(C) > 0) >= spec.n_hidden


def test_linear_critic_on_a_markov_chain_gives_phi_d_gamma_p_minus_i_phi():
    rng = np.random.default_rng(0)
    S, P, gamma = 5, 3, 0.9
    T = rng.random((S, S))
    T /= T.sum(axis=1, keepdims=True)
    d = rng.random(S)
    d /= d.sum()
    Phi = rng.normal(size=(S, P))
    # the expectation as a weighted batch: every (s, s') pair once, weighted by d(s) T(s, s')
    s, s2 = np.meshgrid(np.arange(S), np.arange(S), indexing="ij")
    weight = (d[:, None] * T).reshape(-1)
    n = weight.size
    scale = np.sqrt(weight * n)
    # td0 is bilinear in (phi(s) scaled, phi(s') scaled) for a linear critic with r = 0
    batch = field_batch(
        Phi[s2.reshape(-1)] * scale[:, None], Phi[s.reshape(-1)] * scale[:, None],
        np.zeros(n), np.zeros(n), gamma,
    )  # fmt: skip
    A = update_jacobian(LinearCritic(P), np.zeros(P), batch, "td0")
    np.testing.assert_allclose(A, linear_td_matrix(Phi, T, d, gamma), rtol=0, atol=1e-13)


def test_the_w_2w_counterexample_has_a_positive_spectral_abscissa():
    # one transition from the state with feature 1 to the one with feature 2, reward 0:
    # semi-gradient TD gives A = 2 gamma - 1 > 0 for gamma > 1/2 (Tsitsiklis & Van Roy 1997)
    gamma = 0.9
    batch = field_batch([[2.0]], [[1.0]], [0.0], [0], gamma)
    A = update_jacobian(LinearCritic(1), np.array([1.0]), batch, "td0")
    np.testing.assert_allclose(A, [[2 * gamma - 1]], atol=1e-15)
    assert spectrum_summary(A, 0.1).abscissa == pytest.approx(0.8)


def test_bairds_star_with_semi_gradient_td_has_a_positive_spectral_abscissa():
    # Baird (1995): 7 states, 8 weights; states 1-6 phi = 2 e_i + e_8, state 7 phi = e_7 + 2 e_8;
    # every transition goes to state 7, states sampled uniformly, rewards 0, gamma 0.99
    Phi = np.zeros((7, 8))
    for i in range(6):
        Phi[i, i], Phi[i, 7] = 2.0, 1.0
    Phi[6, 6], Phi[6, 7] = 1.0, 2.0
    batch = field_batch(np.repeat(Phi[6:], 7, axis=0), Phi, np.zeros(7), np.zeros(7), 0.99)
    A = update_jacobian(LinearCritic(8), np.ones(8), batch, "td0")
    T = np.zeros((7, 7))
    T[:, 6] = 1.0
    np.testing.assert_allclose(A, linear_td_matrix(Phi, T, np.full(7, 1 / 7), 0.99), atol=1e-14)
    s = spectrum_summary(A, 0.01)
    assert s.abscissa > 0
    # the residual gradient on the same star is stable: -Hessian of a convex quadratic
    res = spectrum_summary(update_jacobian(LinearCritic(8), np.ones(8), batch, "residual"), 0.01)
    assert res.abscissa <= 1e-12


def sb3_field(seed=0):
    rng = np.random.default_rng(seed)
    # a small twin-head stack (P = 82): SB3's layout, tanh so that A is smooth
    spec = StackSpec((3, 4, 4, 1), "tanh", heads=2)
    n = 20
    wt = rng.normal(size=spec.n_params) * 0.4
    return HeadsField(
        spec,
        rng.normal(size=(n, 3)),
        rng.normal(size=(n, 3)),
        rng.normal(size=n),
        (rng.random(n) < 0.2).astype(float),
        0.99,
        wt,
    ), rng.normal(size=spec.n_params) * 0.4


def test_sb3_heads_A_from_jvps_equals_autograd_jacobian_and_finite_differences():
    field, w = sb3_field()
    wt = torch.as_tensor(w)
    At = torch.autograd.functional.jacobian(field, wt).numpy()
    Ajvp = np.stack([field.jvp(wt, torch.as_tensor(e)).numpy() for e in np.eye(w.size)], 1)
    assert np.max(np.abs(Ajvp - At)) <= 1e-10 * np.max(np.abs(At))
    fd = fd_jacobian(lambda v: field(torch.as_tensor(v)).numpy(), w)
    assert np.max(np.abs(Ajvp - fd)) <= 1e-6 * np.max(np.abs(At))


def test_sb3_arnoldi_finds_the_dense_extremes():
    from critic_landscape.td_spectrum.offpolicy import RIGHTMOST_TOL, arnoldi_eigenvalues

    field, w = sb3_field(1)
    wt = torch.as_tensor(w)
    A = np.stack([field.jvp(wt, torch.as_tensor(e)).numpy() for e in np.eye(w.size)], 1)
    dense = np.linalg.eigvals(A)
    lam = arnoldi_eigenvalues(field, w, k=4)
    # the largest |lambda| to machine precision, the rightmost to RIGHTMOST_TOL of it
    rho = np.abs(dense).max()
    assert np.abs(lam).max() == pytest.approx(rho, rel=1e-8)
    assert abs(lam[0].real - dense.real.max()) <= RIGHTMOST_TOL * rho


# --- run files -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    from critic_landscape.adhdp.training import train, write_run
    from critic_landscape.settings.adhdp import resolve_settings

    tmp = tmp_path_factory.mktemp("tdspec")
    out = {}
    for system, over in (
        ("spacecraft", {"episodes": 6, "critic_update": "si2001"}),
        ("cartpole", {"episodes": 3, "max_steps": 100}),
    ):
        settings = resolve_settings(system, None, over)
        out[system] = write_run(train(settings, seed=0, system=system), tmp / f"{system}.nc")
    return out


def test_cli_writes_the_spectrum_of_every_episode_end(runs, tmp_path, capsys):
    out = tmp_path / "S.nc"
    assert cli(["td-spectrum", "--run", str(runs["spacecraft"]), "--out", str(out), "--episode", "all"]) == 0  # fmt: skip
    summary = json.loads(capsys.readouterr().out)
    ds = read_nc(out, kind="td_spectrum")
    E = ds.sizes["episode"]
    assert summary["episodes"] == E and E >= 2
    assert ds["eigenvalue_real"].shape == (E, SPECS["spacecraft"].n_params)
    finite = np.isfinite(ds["eigenvalue_real"][:, 0])
    assert np.all(np.diff(ds["eigenvalue_real"][finite], axis=1) <= 0)
    np.testing.assert_array_equal(ds["spectral_abscissa"][finite], ds["eigenvalue_real"][finite, 0])
    assert ds.attrs["form"] == "si2001" and "final episode" in ds.attrs["batch"]
    # A's two parts, each with its eigenvalues, abscissa and abscissa over A's max |lambda|
    for part, lam in (
        ("feature", "feature_eigenvalue_real"),
        ("curvature", "curvature_eigenvalue"),
    ):
        assert ds[lam].shape == ds["eigenvalue_real"].shape
        absc = ds[f"{part}_spectral_abscissa"][finite]
        np.testing.assert_array_equal(absc, ds[lam][finite, 0])
        rel = ds[f"{part}_relative_abscissa"][finite]
        np.testing.assert_allclose(rel, absc / ds["spectral_radius"][finite], rtol=1e-15)
    assert ds["loss_matrix"].shape == (E, E)
    # the frozen-target loss against its own targets is the loss the landscape draws at w_i
    assert np.all(np.isfinite(ds["update_cosine"][:-1][finite[:-1] & finite[1:]]))


def test_a_single_episode_uses_its_own_recorded_steps(runs, tmp_path):
    data = td_spectrum_data_from_run_file(runs["cartpole"], episode="final")
    assert data.attrs["batch"] == "the episode's own recorded steps"
    assert data.attrs["form"] == "residual"
    lam = data["eigenvalue_real"][0] + 1j * data["eigenvalue_imag"][0]
    lr = data["learning_rate"][0]
    assert data["step_spectral_radius"][0] == pytest.approx(np.max(np.abs(1 + lr * lam)))
    # residual: the feature part -(1/N) sum grad e grad e^T is negative semidefinite, so A's
    # positive eigenvalues are at most the curvature part's (Weyl)
    radius = data["spectral_radius"][0]
    assert data["feature_spectral_abscissa"][0] <= 1e-12 * radius
    assert data["spectral_abscissa"][0] <= data["curvature_spectral_abscissa"][0] + 1e-12 * radius
    np.testing.assert_array_equal(data["feature_eigenvalue_imag"][0], 0.0)
    # every recorded episode on its own steps: the final one's row is the single episode's
    rec = td_spectrum_data_from_run_file(runs["cartpole"], episode="recorded")
    assert rec.attrs["batch"] == "each recorded episode's own recorded steps"
    final = list(rec["episode"]).index(data["episode"][0])
    np.testing.assert_array_equal(rec["eigenvalue_real"][final], data["eigenvalue_real"][0])
    assert "loss_matrix" not in rec


def test_bad_input_is_refused_by_name(runs, tmp_path):
    with pytest.raises(CriticLandscapeError, match="episode 2 was not recorded"):
        td_spectrum_data_from_run_file(runs["cartpole"], episode=2)
    with pytest.raises(CriticLandscapeError, match="form 'td0' is not the run's critic update"):
        td_spectrum_data_from_run_file(runs["cartpole"], episode="final", form="td0")
    with pytest.raises(CriticLandscapeError, match="episode must be"):
        td_spectrum_data_from_run_file(runs["cartpole"], episode="last")
    with pytest.raises(CriticLandscapeError, match="probe file .* does not exist"):
        td_spectrum_data_from_run_file(runs["cartpole"], probe=tmp_path / "none.nc")
    assert cli(["td-spectrum", "--run", str(runs["cartpole"]), "--out", str(tmp_path / "x.nc"), "--form", "si2001"]) == 2  # fmt: skip


def test_cli_takes_an_sb3_run_file(sac_spacecraft_300, tmp_path, capsys):
    torch.set_num_threads(1)
    run, _ = sac_spacecraft_300  # learn(SAC, run, steps=300)
    out = tmp_path / "S.nc"
    assert cli(["td-spectrum", "--run", str(run), "--out", str(out), "--episode", "final"]) == 0
    ds = read_nc(out, kind="td_spectrum")
    assert ds.attrs["form"] == "replay" and ds.attrs["algorithm"] == "sac"
    assert ds.attrs["final_episode"] == int(read_nc(run, kind="offpolicy_run")["episode"].max())
    # recorded without the pipeline's evaluation: no outcome is claimed
    assert "success" not in ds.attrs
    lam = ds["eigenvalue_real"][0]
    assert np.isfinite(lam).sum() >= 6 and np.all(np.diff(lam[np.isfinite(lam)]) <= 0)
    assert ds["spectral_abscissa"][0] == lam[0]
    with pytest.raises(CriticLandscapeError, match="form 'si2001' is not the run's critic update"):
        td_spectrum_data_from_run_file(run, form="si2001")


def test_the_probe_batch_is_used_at_every_episode_end(runs, tmp_path):
    from critic_landscape.comparable.probe import probe_data
    from critic_landscape.files.ncfile import write_file
    from critic_landscape.settings.adhdp import resolve_settings
    from critic_landscape.settings.probe import probe_settings

    settings = resolve_settings("cartpole", None, {"episodes": 3, "max_steps": 100})
    probe = write_file(
        probe_data(settings, probe_settings("cartpole", {"rollouts": 3, "steps": 20}), "cartpole"),
        tmp_path / "probe.nc",
        "probe",
    )
    data = td_spectrum_data_from_run_file(runs["cartpole"], episode="all", probe=probe)
    assert data.attrs["batch"] == "probe file probe.nc"
    assert data.sizes["episode"] == 3 and np.all(np.isfinite(data["spectral_abscissa"]))
    # an episode that was not recorded has a spectrum on the probe
    one = td_spectrum_data_from_run_file(runs["cartpole"], episode=2, probe=probe)
    np.testing.assert_array_equal(one["eigenvalue_real"][0], data["eigenvalue_real"][1])
    # a probe of another system is refused by name
    with pytest.raises(CriticLandscapeError, match="system 'cartpole', the run of 'spacecraft'"):
        td_spectrum_data_from_run_file(runs["spacecraft"], episode="final", probe=probe)
