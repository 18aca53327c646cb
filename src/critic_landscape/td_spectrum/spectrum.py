"""The stability spectrum of a run's own critic update at its episode ends (docs/td_spectrum.md).

For each episode end i, the Jacobian A(w_i) of the form's expected update field
(:mod:`critic_landscape.td_spectrum.field`) on a batch, its eigenvalues and statistics; with
``episode="all"`` also two views of the moving target on one fixed batch:

* the cross-episode loss matrix M_ij = L(w_i; targets frozen at w_j), the paper's frozen-target
  loss (td_form of ``AUTO_TD_FORM``) of the weights of episode i against the targets of j;
* the cosine between the actual update w_{i+1} - w_i and the negative gradient of the
  frozen-target loss at w_i (= the frozen form's field g(w_i)).

Batches: an episode's own recorded steps (a single recorded episode), the system's probe file
(``probe``), or, for ``all`` without a probe, one fixed batch: the run's final recorded episode.
numpy and netCDF4 only (an off-policy run goes to ``td_spectrum_offpolicy``, torch).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec
from critic_landscape.files.io import json_attr
from critic_landscape.files.ncfile import NcData, file_kind, values_in
from critic_landscape.files.runs import (
    RUN_LANDSCAPE_VARIABLES,
    episode_number,
    gamma_of,
    read_run,
    resolve_episode,
)
from critic_landscape.files.variables import declared
from critic_landscape.landscape.batch import AUTO_TD_FORM, critic_update_of
from critic_landscape.landscape.run_landscape import run_reference_batch
from critic_landscape.td_spectrum.field import (
    FIELD_FORMS,
    Critic,
    FieldBatch,
    critic_values_and_grads,
    excited_subspace,
    field_batch,
    field_gradients,
    field_parts,
    jacobian_terms,
    part_spectrum,
    spectrum_summary,
    update_field,
)

TD_SPECTRUM_KIND = "td_spectrum"
# the frozen-target field whose negative is the gradient of the paper's landscape loss
FROZEN_FIELD = {"si2001": "si2001", "residual": "si2001", "td0": "td0"}
# episode selections besides a number
EPISODE_CHOICES = ("final", "mid", "all", "recorded")
# run-file variables read besides the landscape's
_EXTRA = ("episode_critic_lr_factor", "critic_loss", "step_episode", "episode_length")


def check_form_request(form: str | None, critic_update: str, where: str) -> str:
    """The form to analyse: the run's own ``critic_update`` (None, or the same name); another
    form is refused (the field of an update the run did not use is not its stability)."""
    if critic_update not in FIELD_FORMS:
        raise CriticLandscapeError(
            f"{where}: critic_update {critic_update!r} has no update field (known: {', '.join(FIELD_FORMS)})"
        )
    if form is not None and form != critic_update:
        raise CriticLandscapeError(
            f"{where}: form {form!r} is not the run's critic update ({critic_update!r}); the "
            "spectrum is of the update the run used"
        )
    return critic_update


def probe_field_batch(
    probe_path: str | Path, ds: NcData, spec: MLPSpec, gamma: float
) -> FieldBatch:
    """The probe file's transitions (``landscape.probe.read_probe``) as a :class:`FieldBatch`,
    checked to belong to the run (``check_probe_for_run``: system, model, width, scale)."""
    from critic_landscape.comparable.probe_file import check_probe_for_run, read_probe

    probe = read_probe(probe_path)
    check_probe_for_run(probe, ds.attrs, spec, f"probe file {probe_path}")
    x = values_in(probe, "probe_critic_input", ("sample", ...)).astype(np.float64)
    xp = values_in(probe, "probe_prev_critic_input", ("sample", ...)).astype(np.float64)
    return field_batch(x, xp, probe["probe_reward"], probe["probe_failed"], gamma)


def recorded_field_batch(ds: NcData, ep: int, spec: MLPSpec) -> FieldBatch:
    """The recorded steps of episode ``ep`` (finite rows) as a :class:`FieldBatch`."""
    # residual's reference batch needs no centre (nothing frozen): the steps as recorded
    ref, _, _ = run_reference_batch(ds, ep, spec, np.zeros(spec.n_params), "residual")
    return field_batch(ref.critic_input, ref.prev_critic_input, ref.reward, ref.failed, ref.gamma)


def episode_selection(ds: NcData, episode: Any, where: str) -> list[int] | int:
    """All episodes (``all``), the recorded ones (``recorded``) or one episode number (final,
    mid, N: in the run)."""
    if isinstance(episode, str) and episode == "all":
        return [int(e) for e in values_in(ds, "episode")]
    if isinstance(episode, str) and episode == "recorded":
        recorded = set(np.unique(values_in(ds, "record_episode")).tolist())
        if "recorded_episodes" in ds.attrs:
            recorded &= set(json_attr(ds, "recorded_episodes"))
        return sorted(int(e) for e in recorded)
    ep = episode_number(ds, episode, where)
    if ep not in set(values_in(ds, "episode").tolist()):
        raise CriticLandscapeError(
            f"{where}: episode {ep} is not in the run (episodes 1..{int(values_in(ds, 'episode').max())})"
        )
    return ep


def episode_learning_rates(ds: NcData, episodes: Sequence[int]) -> np.ndarray:
    """The critic rate of each episode [1]: lr_critic times the episode's growth factor."""
    settings = json_attr(ds, "config")
    lr = float(settings["lr_critic"])
    if "episode_critic_lr_factor" not in ds:
        return np.full(len(episodes), lr)
    all_eps = values_in(ds, "episode")
    factor = values_in(ds, "episode_critic_lr_factor")
    return np.array([lr * float(factor[np.flatnonzero(all_eps == e)[0]]) for e in episodes])


def episode_mean_loss(ds: NcData, episodes: Sequence[int]) -> np.ndarray:
    """Mean per-step critic loss E_c of each episode (NaN where it has no step)."""
    loss = values_in(ds, "critic_loss").astype(np.float64)
    step_ep = values_in(ds, "step_episode")
    out = np.full(len(episodes), np.nan)
    if loss.size == 0:
        return out
    sums = np.bincount(step_ep, weights=np.where(np.isfinite(loss), loss, 0.0))
    counts = np.bincount(step_ep, weights=np.isfinite(loss).astype(float))
    for k, e in enumerate(episodes):
        if e < counts.size and counts[e] > 0:
            out[k] = sums[e] / counts[e]
    return out


def frozen_loss_matrix(
    spec: MLPSpec, weights: np.ndarray, batch: FieldBatch, frozen_form: str
) -> np.ndarray:
    """M_ij (E, E): the frozen-target loss of weights i against targets frozen at weights j.

    si2001: mean_t 1/2 (gamma J_i(x_c) - (J_j(x_p) - r))^2; td0 (semi_gradient): mean_t 1/2
    (J_i(x_p) - (r + gamma (1 - f) J_j(x_c)))^2. Expanded as a^2 - 2ab + b^2 over the batch.
    """
    E, N = weights.shape[0], batch.n_samples
    Jc = np.full((E, N), np.nan)
    Jp = np.full((E, N), np.nan)
    for i, w in enumerate(weights):
        if np.all(np.isfinite(w)):
            Jc[i] = critic_values_and_grads(spec, w, batch.critic_input)[0]
            Jp[i] = critic_values_and_grads(spec, w, batch.prev_critic_input)[0]
    g = batch.gamma
    if frozen_form == "si2001":
        a, b = g * Jc, Jp - batch.reward
    else:
        a, b = Jp, batch.reward + g * (batch.failed == 0) * Jc
    with np.errstate(over="ignore", invalid="ignore"):
        M = 0.5 * (
            np.mean(a * a, axis=1)[:, None] - 2.0 * (a @ b.T) / N + np.mean(b * b, axis=1)[None, :]
        )
    return np.maximum(M, 0.0)


def cosine(u: np.ndarray, v: np.ndarray) -> float:
    """cos(u, v); NaN if either is zero or non-finite."""
    nu, nv = np.linalg.norm(u), np.linalg.norm(v)
    if not (np.isfinite(nu) and np.isfinite(nv)) or nu == 0 or nv == 0:
        return float("nan")
    return float(u @ v / (nu * nv))


def spectra(
    spec: Critic,
    weights: np.ndarray,
    batches: Sequence[FieldBatch],
    form: str,
    lrs: np.ndarray,
    cosines: bool = False,
) -> dict[str, np.ndarray]:
    """Per episode end (rows of weights (E, P), one batch each or one shared): eigenvalues and
    the statistics of A, of the target-held A and of A's feature and curvature parts
    (:class:`~critic_landscape.td_spectrum.field.Jacobians`); with ``cosines`` (one shared
    batch) also the cosines of each update w_{i+1} - w_i with the frozen-target and the form's
    fields at w_i."""
    E, P = weights.shape
    names = (
        "abscissa", "radius", "share", "relative", "excited", "biggest",
        "held_abscissa", "held_radius", "cos_frozen", "cos_form",
        "feature_abscissa", "feature_relative", "curvature_abscissa", "curvature_relative",
    )  # fmt: skip
    out = {k: np.full(E, np.nan) for k in names}
    lam = np.full((E, P), np.nan + 0j)
    lam_feature = np.full((E, P), np.nan + 0j)
    lam_curvature = np.full((E, P), np.nan)
    frozen = FROZEN_FIELD[form]
    for i in range(E):
        w, batch = weights[i], batches[i if len(batches) > 1 else 0]
        if not np.all(np.isfinite(w)):
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            parts = field_parts(spec, w, batch)
            terms = jacobian_terms(spec, w, batch, form, parts)
            A, A_held = terms.full, terms.held
            basis = excited_subspace(field_gradients(spec, w, batch, parts))
            s = spectrum_summary(A, float(lrs[i]), basis)
            # residual holds nothing: its held A is A
            held = s if A_held is A else spectrum_summary(A_held, float(lrs[i]))
            biggest = float(np.max(np.abs(s.eigenvalues)))
            # residual's feature part is -(1/N) sum grad e_t grad e_t^T: symmetric
            feature = part_spectrum(terms.feature, biggest, symmetric=form == "residual")
            curvature = part_spectrum(terms.curvature, biggest, symmetric=True)
            if cosines and i + 1 < E and np.all(np.isfinite(weights[i + 1])):
                step = weights[i + 1] - w
                out["cos_frozen"][i] = cosine(step, update_field(spec, w, batch, frozen, parts))
                out["cos_form"][i] = cosine(step, update_field(spec, w, batch, form, parts))
        lam[i] = s.eigenvalues
        out["abscissa"][i], out["radius"][i], out["share"][i] = (
            s.abscissa,
            s.step_radius,
            s.positive_share,
        )
        out["relative"][i], out["excited"][i] = s.relative_abscissa, s.excited_abscissa
        out["biggest"][i] = biggest
        out["held_abscissa"][i], out["held_radius"][i] = held.abscissa, held.step_radius
        lam_feature[i], out["feature_abscissa"][i], out["feature_relative"][i] = feature
        lam_curvature[i], out["curvature_abscissa"][i], out["curvature_relative"][i] = (
            curvature[0].real,
            curvature[1],
            curvature[2],
        )
    out["real"], out["imag"] = lam.real, lam.imag
    out["feature_real"], out["feature_imag"] = lam_feature.real, lam_feature.imag
    out["curvature"] = lam_curvature
    return out


def td_spectrum_data_from_run_file(
    run_path: str | Path,
    episode: Any = "final",
    probe: str | Path | None = None,
    form: str | None = None,
    records: Sequence[str | Path] = (),
) -> NcData:
    """The TD spectrum of a run (ADHDP or off-policy) at one episode end or at every one.

    episode: ``final``, ``mid``, a number, ``all`` or ``recorded`` (every recorded episode, each
    on its own steps). probe: a probe file whose batch is used at every episode (else a single
    episode's own recorded steps, and for ``all`` the final recorded episode's). form: the run's critic_update (None = the run's; another is refused).
    """
    if not (
        (isinstance(episode, str) and episode in EPISODE_CHOICES)
        or isinstance(episode, (int, np.integer))
        or (isinstance(episode, str) and episode.strip().lstrip("-").isdigit())
    ) or isinstance(episode, bool):
        raise CriticLandscapeError(
            f"episode must be 'final', 'mid', 'all', 'recorded' or an integer, got {episode!r}"
        )
    if probe is not None and not Path(probe).exists():
        raise CriticLandscapeError(f"probe file {probe} does not exist")
    if file_kind(run_path, "run file") == "offpolicy_run":
        from critic_landscape.td_spectrum.offpolicy import offpolicy_td_spectrum_data

        if probe is not None or records:
            raise CriticLandscapeError(
                f"run file {run_path} is an off-policy run: its batches are its replay batches "
                "(no probe or record files)"
            )
        return offpolicy_td_spectrum_data(run_path, episode, form)
    where = f"run file {run_path}"
    ds = read_run(run_path, records, (*RUN_LANDSCAPE_VARIABLES, *_EXTRA))
    critic_update = check_form_request(form, critic_update_of(ds, where), where)
    spec = _critic_spec(ds, where)
    gamma = gamma_of(ds, where)
    selection = episode_selection(ds, episode, where)
    all_eps = values_in(ds, "episode")
    W = values_in(ds, "critic_weights", ("episode", ...)).astype(np.float64)
    own: list[FieldBatch] = []
    if probe is not None:
        batch = probe_field_batch(probe, ds, spec, gamma)
        batch_label, batch_episode = f"probe file {Path(probe).name}", -1
    elif episode == "recorded":
        own = [recorded_field_batch(ds, ep, spec) for ep in selection]
        batch = own[-1]
        batch_label, batch_episode = "each recorded episode's own recorded steps", -1
    elif isinstance(selection, int):
        ep = resolve_episode(ds, selection, where)  # refuses an episode not recorded
        batch = recorded_field_batch(ds, ep, spec)
        batch_label, batch_episode = "the episode's own recorded steps", ep
    else:
        ep = resolve_episode(ds, "final", where)
        batch = recorded_field_batch(ds, ep, spec)
        batch_label = (
            f"fixed: the recorded steps of the run's final episode {ep}, at every episode end"
        )
        batch_episode = ep
    episodes = selection if isinstance(selection, list) else [selection]
    rows = np.array([int(np.flatnonzero(all_eps == e)[0]) for e in episodes])
    weights = W[rows]
    lrs = episode_learning_rates(ds, episodes)
    res = spectra(spec, weights, own or [batch], critic_update, lrs, cosines=episode == "all")
    out = _spectrum_dataset(episodes, res, lrs, weights)
    out.add(
        "critic_loss_mean",
        *declared("td_spectrum", "critic_loss_mean", episode_mean_loss(ds, episodes)),
    )
    frozen = FROZEN_FIELD[critic_update]
    if episode == "all":
        _add_moving_target(out, spec, weights, batch, frozen, episodes, res)
    settings = json_attr(ds, "config")
    out.attrs.update(
        {
            "form": critic_update,
            "frozen_form": AUTO_TD_FORM[critic_update],
            "batch": batch_label,
            "batch_episode": int(batch_episode),
            "n_samples": batch.n_samples if not own else int(sum(b.n_samples for b in own)),
            "gamma": gamma,
            "target_critic": int(
                float(settings.get("target_critic_tau", 0) or 0) > 0
                or int(settings.get("target_critic_every", 0) or 0) > 0
            ),
            "system": ds.attrs.get("system", "unknown"),
            "model": ds.attrs.get("model", "unknown"),
            "seed": int(ds.attrs.get("seed", -1)),
            "diverged": int(ds.attrs.get("diverged", 0)),
            "success": int(ds.attrs.get("success", 0)),
            "final_episode": int(ds.attrs.get("final_episode", all_eps.max())),
            "episode_request": str(episode),
            "run_file": str(run_path),
            "field": (
                "g(w) = -(1/N) sum_t e_t(w) G_t(w), e_t and G_t of the form, both J terms at w;"
                " A = dg/dw (closed form)"
            ),
        }
    )
    return out


def _critic_spec(ds: NcData, where: str) -> MLPSpec:
    from critic_landscape.files.contracts import spec_from_attrs

    spec = spec_from_attrs(ds.attrs, "critic_spec", where)
    if not isinstance(spec, MLPSpec):
        raise CriticLandscapeError(f"{where}: critic_spec is not a one-hidden-layer MLPSpec")
    return spec


def _spectrum_dataset(
    episodes: Sequence[int], res: dict[str, np.ndarray], lrs: np.ndarray, weights: np.ndarray
) -> NcData:
    out = NcData()
    E, P = res["real"].shape
    out.add("episode", *declared("td_spectrum", "episode", np.asarray(episodes, np.int64)), coord=True)  # fmt: skip
    out.add("eigen", *declared("td_spectrum", "eigen", np.arange(P), long_name="eigenvalue index, by decreasing real part"), coord=True)  # fmt: skip
    out.add("eigenvalue_real", *declared("td_spectrum", "eigenvalue_real", res["real"], long_name="real part of the eigenvalues of A = dg/dw, sorted by decreasing real part"))  # fmt: skip
    out.add("eigenvalue_imag", *declared("td_spectrum", "eigenvalue_imag", res["imag"], long_name="imaginary part of the eigenvalues of A = dg/dw"))  # fmt: skip
    # The dense spectrum's wording; td_spectrum.offpolicy words its Arnoldi estimates.
    worded = {
        "spectral_abscissa": ("abscissa", "spectral abscissa max Re(lambda) of A"),
        "step_spectral_radius": ("radius", "spectral radius of I + lr A, one inner cycle's linearised map"),
    }  # fmt: skip
    for name, (key, long_name) in worded.items():
        out.add(name, *declared("td_spectrum", name, res[key], long_name=long_name))
    series = {
        "spectral_radius": "biggest",
        "positive_share": "share",
        "relative_abscissa": "relative",
        "excited_relative_abscissa": "excited",
        "held_spectral_abscissa": "held_abscissa",
        "held_step_spectral_radius": "held_radius",
    }
    for name, key in series.items():
        out.add(name, *declared("td_spectrum", name, res[key]))
    split = {
        "feature_eigenvalue_real": "feature_real",
        "feature_eigenvalue_imag": "feature_imag",
        "curvature_eigenvalue": "curvature",
        "feature_spectral_abscissa": "feature_abscissa",
        "feature_relative_abscissa": "feature_relative",
        "curvature_spectral_abscissa": "curvature_abscissa",
        "curvature_relative_abscissa": "curvature_relative",
    }
    for name, key in split.items():
        out.add(name, *declared("td_spectrum", name, res[key]))
    out.add("learning_rate", *declared("td_spectrum", "learning_rate", lrs))  # fmt: skip
    with np.errstate(over="ignore", invalid="ignore"):
        norm = np.linalg.norm(weights, axis=1)
    out.add("critic_weight_norm", *declared("td_spectrum", "critic_weight_norm", norm))  # fmt: skip
    return out


def _add_moving_target(
    out: NcData,
    spec: MLPSpec,
    weights: np.ndarray,
    batch: FieldBatch,
    frozen: str,
    episodes: Sequence[int],
    res: dict[str, np.ndarray],
) -> None:
    """M_ij and the update cosines (to the frozen-target gradient and to the form's field)."""
    M = frozen_loss_matrix(spec, weights, batch, frozen)
    out.add("target_episode", *declared("td_spectrum", "target_episode", np.asarray(episodes, np.int64)), coord=True)  # fmt: skip
    out.add("loss_matrix", *declared("td_spectrum", "loss_matrix", M))  # fmt: skip
    out.add("update_cosine", *declared("td_spectrum", "update_cosine", res["cos_frozen"]))  # fmt: skip
    out.add("update_cosine_form", *declared("td_spectrum", "update_cosine_form", res["cos_form"]))  # fmt: skip
