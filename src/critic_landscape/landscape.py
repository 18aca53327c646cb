"""Critic match loss over a plane in critic weight space (paper Sections 2.1, 2.3, 4.5).

Pipeline: a *reference batch* (every step of one recorded episode) is frozen together with its
targets; the critic match loss

    L(w) = mean_t 1/2 (a J_w(x_t) + b J_w(xprev_t) - y_t)^2

is then evaluated at ``w = c + alpha d1 + beta d2`` over a grid (the coefficients ``a``, ``b``
and the targets ``y_t`` depend on ``td_form``, see :class:`ReferenceBatch`: the frozen-target
forms have one term and targets computed once with the centre weights, the live Bellman
residual has both terms and no frozen part), and the recorded episode-end weights are
projected on the plane as the optimization path.

Two engines give the same numbers (tests hold them to 1e-12 relative):

* ``torch``: any ``torch.nn.Module`` critic, via ``torch.func.functional_call`` vmapped over a
  chunk of grid points; chunks (over grid points and, if needed, samples) are sized from the
  module's activation footprint so that memory stays bounded whatever the grid or batch.
* ``mlp``: the paper's one-hidden-layer MLPs (:class:`~critic_landscape.networks.MLPSpec`). The
  hidden pre-activations are linear in the weights, so ``q = Qc + alpha Qa + beta Qb`` with three
  (hidden, samples) arrays precomputed once; a numba kernel then fuses the plane step, a
  vectorizable tanh (:func:`_tanh`), the output layer and the squared-error reduction, looping
  over sample blocks that stay in L2 cache. Its cost is ~one tanh per grid point x hidden unit
  x sample, the floor of docs/design.md section 8 (benchmarks/landscape_throughput.py).

All arithmetic is float64.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np
import xarray as xr

from . import CriticLandscapeError
from .io import json_attr, open_checked, write_netcdf
from .networks import MLPSpec, torch_module, unflatten
from .projection import (
    PROJECTIONS,
    Plane,
    filter_plane,
    hessian_plane,
    param_shapes,
    pca_plane,
    project,
    random_plane,
)

TD_FORMS = ("si2001", "semi_gradient", "residual")
# What a caller may ask for: a form, or "auto" (the frozen-target form of the run's update).
TD_FORM_REQUESTS = ("auto", *TD_FORMS)
# The trainer's critic update forms (training setting critic_update) and the td_form "auto"
# picks for each: the paper's frozen-target loss in the run's own direction (backward for the
# two forms whose error is gamma J(t) - (J(t-1) - r(t)), forward for TD(0)).
AUTO_TD_FORM = {"si2001": "si2001", "residual": "si2001", "td0": "semi_gradient"}
# A run file whose config has no critic_update was made before the setting existed.
DEFAULT_CRITIC_UPDATE = "si2001"
ENGINES = ("auto", "mlp", "torch")
DEFAULT_RESOLUTION = 51
DEFAULT_MARGIN = 0.25
# Shortest grid axis as a fraction of the longest (see grid_half_extents).
DEFAULT_MIN_ASPECT = 0.1
# Bytes of activations one torch chunk may hold (a few temporaries of this size live at once);
# 8 MB measured fastest among 0.5-128 MB for the spacecraft critic on the reference machine.
DEFAULT_TORCH_CHUNK_BYTES = 8 * 1024**2
# Bytes of the three (hidden, block) arrays the MLP kernel sweeps per sample block: well inside
# the 2 MB per-core L2 of the reference machine, so every grid point re-reads them from cache.
MLP_BLOCK_BYTES = 384 * 1024
# Grid points per grid_loss block (its coordinate arrays and per-call precomputation).
GRID_BLOCK_POINTS = 1 << 16

RUN_REQUIRED = (
    "episode",
    "critic_weights",
    "record_episode",
    "record_critic_input",
    "record_prev_critic_input",
    "record_reward",
    "record_failed",
)

Critic = Any  # an MLPSpec or a torch.nn.Module mapping (N, n_in) -> (N,) or (N, 1)


# --------------------------------------------------------------------------------------------
# Reference batch
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ReferenceBatch:
    """One episode's data with its loss targets (frozen at the centre weights where they use J).

    critic_input: (N, n_in) the input whose J(t) the critic cycles update at step t.
    prev_critic_input: (N, n_in) the input that produced J(t-1). reward: (N,) r(t). failed: (N,)
    1 at a failure step. target: (N,) target y_t. gamma: discount. The loss is
    ``mean_t 1/2 (a J_w(critic_input_t) + b J_w(prev_critic_input_t) - y_t)^2`` with
    ``(a, b) = coefficients`` set by td_form:

    * ``si2001``: (gamma, 0), y_t = J_c(prev_t) - r_t (ADHDP's e_c; its per-sample gradient is
      exactly the appendix's critic update).
    * ``semi_gradient``: (0, 1), y_t = r_t + gamma J_c(input_t) (r_t at a failure step).
    * ``residual``: (gamma, -1), y_t = -r_t: the live Bellman residual gamma J_w(t) - J_w(t-1)
      + r(t), both terms from w (also at a failure step, as the residual trainer does).
    """

    critic_input: np.ndarray
    prev_critic_input: np.ndarray
    reward: np.ndarray
    failed: np.ndarray
    target: np.ndarray
    gamma: float
    td_form: str

    @property
    def n_samples(self) -> int:
        return int(self.target.size)

    @property
    def coefficients(self) -> tuple[float, float]:
        """(a, b): the loss's weights on J_w(critic_input) and J_w(prev_critic_input)."""
        gamma = float(self.gamma)
        if self.td_form == "si2001":
            return gamma, 0.0
        if self.td_form == "semi_gradient":
            return 0.0, 1.0
        if self.td_form == "residual":
            return gamma, -1.0
        raise CriticLandscapeError(
            f"unknown td_form {self.td_form!r} (known: {', '.join(TD_FORMS)})"
        )

    @property
    def terms(self) -> tuple[tuple[float, np.ndarray], ...]:
        """(coefficient, inputs (N, n_in)) of each J_w term of the prediction, zero terms left out.

        One term for the frozen-target forms, two (input first) for ``residual``.
        """
        a, b = self.coefficients
        return tuple(
            (c, x) for c, x in ((a, self.critic_input), (b, self.prev_critic_input)) if c != 0.0
        )

    def _single_term(self) -> tuple[float, np.ndarray]:
        terms = self.terms
        if len(terms) != 1:
            raise CriticLandscapeError(
                f"td_form {self.td_form!r} scores J_w on two inputs; use ReferenceBatch.terms"
            )
        return terms[0]

    @property
    def prediction_input(self) -> np.ndarray:
        """(N, n_in) inputs whose critic output the loss scores (one-term forms only)."""
        return self._single_term()[1]

    @property
    def prediction_scale(self) -> float:
        """Factor s on J_w in the loss: gamma (si2001) or 1 (semi_gradient); one-term forms only."""
        return self._single_term()[0]


def _check_td_form(td_form: str) -> None:
    if td_form not in TD_FORMS:
        hint = (
            " ('auto' needs the run's critic_update: resolve_td_form)" if td_form == "auto" else ""
        )
        raise CriticLandscapeError(
            f"unknown td_form {td_form!r} (known: {', '.join(TD_FORMS)}){hint}"
        )


def check_td_form_request(td_form: Any) -> str:
    """Validate a requested td_form: ``auto`` or one of TD_FORMS."""
    if not isinstance(td_form, str) or td_form not in TD_FORM_REQUESTS:
        # td0 is a trainer's critic_update, easily mistaken for a landscape form.
        hint = (
            f"; critic_update {td_form!r} runs get {AUTO_TD_FORM[td_form]!r} from 'auto'"
            if isinstance(td_form, str) and td_form in AUTO_TD_FORM
            else ""
        )
        raise CriticLandscapeError(
            f"unknown td_form {td_form!r} (known: {', '.join(TD_FORM_REQUESTS)}){hint}"
        )
    return td_form


def critic_update_of(ds: xr.Dataset, where: str = "run file") -> str:
    """The run's critic update form: ``critic_update`` of its ``config`` attribute.

    A run without it was made before the setting existed, hence with ``si2001``.
    """
    config = json_attr(ds, "config") if "config" in ds.attrs else None
    if not isinstance(config, dict) or "critic_update" not in config:
        return DEFAULT_CRITIC_UPDATE
    value = config["critic_update"]
    if not isinstance(value, str):
        raise CriticLandscapeError(f"{where}: critic_update must be a string, got {value!r}")
    return value


def resolve_td_form(td_form: str, critic_update: str) -> str:
    """The td_form a request means for a run with ``critic_update``.

    ``auto`` is the paper's frozen-target loss in the run's own form (AUTO_TD_FORM); any other
    form is taken as given, whatever the run's update (``residual`` on a non-residual run is the
    objective that run's trainer did *not* descend, still a valid analysis).
    """
    check_td_form_request(td_form)
    if td_form != "auto":
        return td_form
    if critic_update not in AUTO_TD_FORM:
        raise CriticLandscapeError(
            f"td_form 'auto': unknown critic_update {critic_update!r} of the run (known: "
            f"{', '.join(AUTO_TD_FORM)}); give td_form explicitly"
        )
    return AUTO_TD_FORM[critic_update]


def reference_batch(
    critic: Critic,
    center: np.ndarray,
    critic_input: np.ndarray,
    prev_critic_input: np.ndarray,
    reward: np.ndarray,
    failed: np.ndarray,
    gamma: float,
    td_form: str = "si2001",
) -> ReferenceBatch:
    """A reference batch with its targets: frozen with the centre weights (P,), or ``-r`` (residual).

    td_form: a concrete form of TD_FORMS (``auto`` needs a run, see :func:`resolve_td_form`).
    """
    _check_td_form(td_form)
    x = np.ascontiguousarray(critic_input, dtype=np.float64)
    xp = np.ascontiguousarray(prev_critic_input, dtype=np.float64)
    r = np.asarray(reward, dtype=np.float64).reshape(-1)
    f = np.asarray(failed).reshape(-1).astype(np.int8)
    if x.ndim != 2 or xp.shape != x.shape or r.size != x.shape[0] or f.size != x.shape[0]:
        raise CriticLandscapeError(
            "reference batch arrays disagree in shape: "
            f"input {x.shape}, prev input {xp.shape}, reward {r.shape}, failed {f.shape}"
        )
    if x.shape[0] == 0:
        raise CriticLandscapeError("reference batch is empty")
    if not (0 < gamma <= 1):
        raise CriticLandscapeError(f"gamma must be in (0, 1], got {gamma}")
    if td_form == "residual":
        # Nothing frozen: both J terms come from the evaluated weights.
        target = -r
    else:
        net = TorchCritic(critic)
        if td_form == "si2001":
            target = net.values(center, xp) - r
        else:
            target = np.where(f != 0, r, r + gamma * net.values(center, x))
    return ReferenceBatch(x, xp, r, f, target, float(gamma), td_form)


# --------------------------------------------------------------------------------------------
# Generic torch engine
# --------------------------------------------------------------------------------------------


def batch_tensors(batch: ReferenceBatch):
    """(x (K, N, n_in), y (N,), coefficients (K,)) torch tensors/floats of a batch's K J terms."""
    import torch

    coef = tuple(float(c) for c, _ in batch.terms)
    x = torch.as_tensor(np.stack([xi for _, xi in batch.terms]))
    return x, torch.as_tensor(batch.target), coef


class TorchCritic:
    """A float64 torch twin of a critic with a flat-vector functional interface.

    critic: an MLPSpec (its :func:`~critic_landscape.networks.torch_module`) or any
    ``nn.Module`` (deep-copied and cast to float64). The flat layout is the order of
    ``module.parameters()``, as for ``torch.nn.utils.vector_to_parameters``.
    """

    def __init__(self, critic: Critic) -> None:
        import torch

        if isinstance(critic, MLPSpec):
            module = torch_module(critic, torch.float64)
        elif isinstance(critic, torch.nn.Module):
            module = copy.deepcopy(critic).to(torch.float64)
        else:
            raise CriticLandscapeError(
                f"a critic must be an MLPSpec or a torch.nn.Module, got {type(critic).__name__}"
            )
        module.eval()
        for p in module.parameters():
            p.requires_grad_(False)
        self.module = module
        named = list(module.named_parameters())
        self.names = [n for n, _ in named]
        self.shapes = [tuple(p.shape) for _, p in named]
        self.sizes = [int(p.numel()) for _, p in named]
        self.n_params = sum(self.sizes)
        self._activation_cache: dict[int, int] = {}

    def _params(self, w):
        import torch

        return {
            n: t.view(s)
            for n, t, s in zip(self.names, torch.split(w, self.sizes), self.shapes, strict=True)
        }

    def _check_w(self, w: np.ndarray) -> np.ndarray:
        w = np.asarray(w, dtype=np.float64)
        if w.shape[-1] != self.n_params:
            raise CriticLandscapeError(
                f"critic has {self.n_params} parameters, weights have {w.shape[-1]}"
            )
        return w

    def output(self, w, x):
        """J (N,) for a flat weight tensor w (P,) and inputs x (N, n_in) (torch, differentiable)."""
        from torch.func import functional_call

        out = functional_call(self.module, self._params(w), (x,))
        if out.numel() != x.shape[0]:
            raise CriticLandscapeError(
                f"the critic must output one value per sample; got shape {tuple(out.shape)} for {x.shape[0]} samples"
            )
        return out.reshape(-1)

    def values(self, w: np.ndarray, x: np.ndarray) -> np.ndarray:
        """J (N,) as numpy for weights (P,) and inputs (N, n_in)."""
        import torch

        w = self._check_w(w)
        with torch.no_grad():
            return (
                self.output(torch.as_tensor(w), torch.as_tensor(np.asarray(x, np.float64)))
                .numpy()
                .copy()
            )

    def prediction(self, w, x, coef):
        """sum_k coef_k J_w(x_k) (N,) (torch, differentiable).

        x: (N, n_in) with a float coef (one term), or (K, N, n_in) with K coefficients; the K
        inputs go through one forward pass of K N rows.
        """
        if x.dim() == 2:
            return coef * self.output(w, x)
        K, N = x.shape[0], x.shape[1]
        if K == 1:
            return coef[0] * self.output(w, x[0])
        J = self.output(w, x.reshape(K * N, x.shape[2])).reshape(K, N)
        out = coef[0] * J[0]
        for k in range(1, K):
            out = out + coef[k] * J[k]
        return out

    def loss_tensor(self, w, x, y, coef):
        """Critic match loss (torch scalar) of flat weights w: mean 1/2 (prediction - y)^2.

        x, coef: as for :meth:`prediction` (a batch's are :func:`batch_tensors`); y: (N,).
        """
        e = self.prediction(w, x, coef) - y
        return 0.5 * (e * e).mean()

    def _sse(self, w, x, y, coef):
        e = self.prediction(w, x, coef) - y
        return (e * e).sum()

    def activation_elements(self, n_in: int) -> int:
        """Floats of activations per sample in one forward pass (from forward hooks)."""
        if n_in in self._activation_cache:
            return self._activation_cache[n_in]
        import torch

        total = [n_in]

        def hook(_mod, _inp, out):
            if isinstance(out, torch.Tensor):
                total[0] += int(out.numel())

        handles = [m.register_forward_hook(hook) for m in self.module.modules()]
        try:
            with torch.no_grad():
                self.module(torch.zeros(1, n_in, dtype=torch.float64))
        finally:
            for h in handles:
                h.remove()
        self._activation_cache[n_in] = total[0]
        return total[0]

    def chunks(
        self, n_samples: int, n_in: int, budget_bytes: int, terms: int = 1
    ) -> tuple[int, int]:
        """(grid points per chunk, samples per chunk) keeping one chunk's activations in budget.

        terms: forward passes per sample (2 for the residual form's two inputs).
        """
        per_sample = 8 * self.activation_elements(n_in) * terms
        samples = int(min(n_samples, max(1, budget_bytes // per_sample)))
        points = int(max(1, min(4096, budget_bytes // (per_sample * samples + 8 * self.n_params))))
        return points, samples

    def losses(
        self,
        n_points: int,
        weights_of: Callable[[int, int], np.ndarray],
        batch: ReferenceBatch,
        budget_bytes: int = DEFAULT_TORCH_CHUNK_BYTES,
    ) -> np.ndarray:
        """Loss (n_points,) of the weights that ``weights_of(g0, g1)`` returns as (g1 - g0, P).

        Weight vectors are generated chunk by chunk, never all at once.
        """
        import torch
        from torch.func import vmap

        x_all, y_all, coef = batch_tensors(batch)
        n = batch.n_samples
        if x_all.shape[1] != n:
            raise CriticLandscapeError("reference batch inputs and target disagree in length")
        points, samples = self.chunks(n, x_all.shape[2], budget_bytes, x_all.shape[0])
        batched = vmap(lambda w, x, y: self._sse(w, x, y, coef), in_dims=(0, None, None))
        sse = np.zeros(n_points)
        with torch.no_grad():
            for g0 in range(0, n_points, points):
                g1 = min(n_points, g0 + points)
                w = torch.as_tensor(self._check_w(weights_of(g0, g1)))
                acc = torch.zeros(g1 - g0, dtype=torch.float64)
                for s0 in range(0, n, samples):
                    s1 = min(n, s0 + samples)
                    acc += batched(w, x_all[:, s0:s1], y_all[s0:s1])
                sse[g0:g1] = acc.numpy()
        return sse / (2.0 * n)


# --------------------------------------------------------------------------------------------
# Fast MLP engine (numba)
# --------------------------------------------------------------------------------------------

# No nnan/ninf: those flags would let LLVM assume away the non-finite checks we rely on. The
# rest lets it vectorize the loops and reassociate the sums.
_FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
_ACT_CODE = {"linear": 0, "bipolar": 1, "tanh": 2}
_ACT_SCALE = {"linear": 1.0, "bipolar": 0.5, "tanh": 1.0}


# Cody-Waite split of ln 2 (fdlibm): k * _LN2_HI is exact for the k <= 58 used here.
_LN2_HI = 6.93147180369123816490e-01
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e00


# error_model="numpy" drops Python's ZeroDivisionError check, which blocks SIMD vectorization.
@numba.njit(fastmath=_FASTMATH, error_model="numpy", inline="always", cache=True)
def _tanh(x):
    """tanh(x) to <= 2 ulp from arithmetic only, so that loops calling it vectorize.

    libm's scalar tanh (what numba calls) costs ~25 ns here, numpy's SIMD tanh ~1.3 ns, this
    ~1.05 ns. With y = 2|x| = k ln2 + r, |r| <= ln2/2: expm1(y) = 2^k expm1(r) + (2^k - 1),
    expm1(r) by its degree-13 Taylor polynomial (truncation < 2e-17 relative), 2^k exact from an
    integer shift, and tanh|x| = expm1(y) / (expm1(y) + 2), which keeps full relative precision
    near 0 (k = 0 gives expm1(r) itself). |x| is clamped at 20, where tanh is 1 in double.
    """
    y = min(abs(x), 20.0) * 2.0
    k = np.int64(y * _INV_LN2 + 0.5)
    kf = np.float64(k)
    r = (y - kf * _LN2_HI) - kf * _LN2_LO
    p = 1.0 / 6227020800.0
    p = p * r + 1.0 / 479001600.0
    p = p * r + 1.0 / 39916800.0
    p = p * r + 1.0 / 3628800.0
    p = p * r + 1.0 / 362880.0
    p = p * r + 1.0 / 40320.0
    p = p * r + 1.0 / 5040.0
    p = p * r + 1.0 / 720.0
    p = p * r + 1.0 / 120.0
    p = p * r + 1.0 / 24.0
    p = p * r + 1.0 / 6.0
    p = p * r + 0.5
    p = p * r + 1.0
    p = p * r
    s = np.float64(np.int64(1) << k)
    em1 = s * p + (s - 1.0)
    return math.copysign(em1 / (em1 + 2.0), x)


@numba.njit(fastmath=_FASTMATH, error_model="numpy", cache=True)
def _tanh_array(x, out):
    """out[:] = _tanh(x[:]) (for tests of the kernel's tanh)."""
    for i in range(x.size):
        out[i] = _tanh(x[i])


@numba.njit(fastmath=_FASTMATH, error_model="numpy", cache=True)
def _mlp_plane_sse(
    qc, qa, qb, w2c, w2a, w2b, b2c, b2a, b2b, out_act, out_scale, y, pred_scale, A, B, block, sse
):
    """Add sum_t (s J(t) - y_t)^2 at plane points (A[g], B[g]) to sse[g].

    qc, qa, qb: (h, N) hidden pre-activations of the centre and of the two directions (hidden
    activation scale folded in). w2*: (h,) output weights, b2*: output bias, each as centre,
    alpha-direction and beta-direction parts. Sample blocks are the outer loop so the block's
    three (h, block) slices stay in cache while every grid point sweeps them.
    """
    h, n = qc.shape
    G = A.shape[0]
    J = np.empty(block)
    for n0 in range(0, n, block):
        nb = min(block, n - n0)
        for g in range(G):
            a = A[g]
            b = B[g]
            bias = b2c + a * b2a + b * b2b
            for k in range(nb):
                J[k] = bias
            for i in range(h):
                w = w2c[i] + a * w2a[i] + b * w2b[i]
                # 1-D row views: with 2-D indexing the loop vectorizes worse (2.3 vs 1.5 ns).
                rc = qc[i, n0 : n0 + nb]
                ra = qa[i, n0 : n0 + nb]
                rb = qb[i, n0 : n0 + nb]
                for k in range(nb):
                    J[k] += w * _tanh(rc[k] + a * ra[k] + b * rb[k])
            acc = 0.0
            if out_act == 0:
                for k in range(nb):
                    e = pred_scale * J[k] - y[n0 + k]
                    acc += e * e
            else:
                for k in range(nb):
                    e = pred_scale * _tanh(out_scale * J[k]) - y[n0 + k]
                    acc += e * e
            sse[g] += acc


@numba.njit(fastmath=_FASTMATH, error_model="numpy", cache=True)
def _mlp_plane_sse_pair(
    qc, qa, qb, pc, pa, pb, w2c, w2a, w2b, b2c, b2a, b2b, out_act, out_scale, y, s1, s2, A, B,
    block, sse,
):  # fmt: skip
    """Add sum_t (s1 J(x_t) + s2 J(xprev_t) - y_t)^2 at plane points (A[g], B[g]) to sse[g].

    As :func:`_mlp_plane_sse` for a prediction on two inputs (the residual form): qc, qa, qb
    (h, N) are the hidden pre-activations of x, pc, pa, pb those of xprev, sharing the output
    layer. A separate kernel, so that the one-term kernel keeps its code and speed.
    """
    h, n = qc.shape
    G = A.shape[0]
    J1 = np.empty(block)
    J2 = np.empty(block)
    for n0 in range(0, n, block):
        nb = min(block, n - n0)
        for g in range(G):
            a = A[g]
            b = B[g]
            bias = b2c + a * b2a + b * b2b
            for k in range(nb):
                J1[k] = bias
                J2[k] = bias
            for i in range(h):
                w = w2c[i] + a * w2a[i] + b * w2b[i]
                # Two loops of three streams each vectorize like the one-term kernel's loop.
                rc = qc[i, n0 : n0 + nb]
                ra = qa[i, n0 : n0 + nb]
                rb = qb[i, n0 : n0 + nb]
                for k in range(nb):
                    J1[k] += w * _tanh(rc[k] + a * ra[k] + b * rb[k])
                rc = pc[i, n0 : n0 + nb]
                ra = pa[i, n0 : n0 + nb]
                rb = pb[i, n0 : n0 + nb]
                for k in range(nb):
                    J2[k] += w * _tanh(rc[k] + a * ra[k] + b * rb[k])
            acc = 0.0
            if out_act == 0:
                for k in range(nb):
                    e = s1 * J1[k] + s2 * J2[k] - y[n0 + k]
                    acc += e * e
            else:
                for k in range(nb):
                    e = s1 * _tanh(out_scale * J1[k]) + s2 * _tanh(out_scale * J2[k]) - y[n0 + k]
                    acc += e * e
            sse[g] += acc


def _mlp_split(spec: MLPSpec, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    W1, b1, W2, b2 = unflatten(spec, v)
    return W1, b1, W2[0], float(b2[0])


def mlp_plane_loss(
    spec: MLPSpec,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    batch: ReferenceBatch,
    block_bytes: int = MLP_BLOCK_BYTES,
) -> np.ndarray:
    """Fast-path loss at plane points (alpha[g], beta[g]) (G,) for a one-output MLPSpec."""
    if spec.n_out != 1:
        raise CriticLandscapeError(f"a critic has one output, this MLPSpec has {spec.n_out}")
    if plane.n_params != spec.n_params:
        raise CriticLandscapeError(
            f"plane has {plane.n_params} weights, the critic {spec.n_params}"
        )
    A = np.ascontiguousarray(alpha, dtype=np.float64).reshape(-1)
    B = np.ascontiguousarray(beta, dtype=np.float64).reshape(-1)
    if A.shape != B.shape:
        raise CriticLandscapeError("alpha and beta must have the same number of points")
    terms = batch.terms
    for _, x in terms:
        if x.shape[1] != spec.n_in:
            raise CriticLandscapeError(
                f"critic takes {spec.n_in} inputs, the batch has {x.shape[1]}"
            )
    k = _ACT_SCALE[spec.activation]
    parts = [_mlp_split(spec, v) for v in (plane.center, plane.directions[0], plane.directions[1])]
    # Hidden pre-activations are linear in (W1, b1): precompute them for c, d1, d2 once, per input.
    q = [
        np.ascontiguousarray(k * (W1 @ x.T + b1[:, None]))
        for _, x in terms
        for W1, b1, _, _ in parts
    ]
    y = np.ascontiguousarray(batch.target)
    if not all(np.all(np.isfinite(a)) for a in (*q, y, A, B)):
        raise CriticLandscapeError("non-finite values in the plane, the batch or the grid")
    # Each sample block holds three (hidden, block) arrays per term.
    block = int(max(8, min(batch.n_samples, block_bytes // (24 * len(terms) * spec.n_hidden))))
    sse = np.zeros(A.size)
    w2 = [np.ascontiguousarray(part[2]) for part in parts]
    b2 = [part[3] for part in parts]
    out_act, out_scale = _ACT_CODE[spec.output], _ACT_SCALE[spec.output]
    if len(terms) == 1:
        _mlp_plane_sse(
            q[0], q[1], q[2], w2[0], w2[1], w2[2], b2[0], b2[1], b2[2], out_act, out_scale,
            y, terms[0][0], A, B, block, sse,
        )  # fmt: skip
    elif len(terms) == 2:
        _mlp_plane_sse_pair(
            q[0], q[1], q[2], q[3], q[4], q[5], w2[0], w2[1], w2[2], b2[0], b2[1], b2[2],
            out_act, out_scale, y, terms[0][0], terms[1][0], A, B, block, sse,
        )  # fmt: skip
    else:
        raise CriticLandscapeError(f"the mlp engine takes one or two J terms, got {len(terms)}")
    return sse / (2.0 * batch.n_samples)


# --------------------------------------------------------------------------------------------
# Public evaluation functions
# --------------------------------------------------------------------------------------------


def _pick_engine(critic: Critic, engine: str) -> str:
    if engine not in ENGINES:
        raise CriticLandscapeError(f"unknown engine {engine!r} (known: {', '.join(ENGINES)})")
    if engine == "auto":
        return "mlp" if isinstance(critic, MLPSpec) and critic.n_out == 1 else "torch"
    if engine == "mlp" and not isinstance(critic, MLPSpec):
        raise CriticLandscapeError("engine 'mlp' needs an MLPSpec critic")
    return engine


def plane_loss(
    critic: Critic,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    batch: ReferenceBatch,
    engine: str = "auto",
    torch_chunk_bytes: int = DEFAULT_TORCH_CHUNK_BYTES,
) -> np.ndarray:
    """Critic match loss at plane points (alpha[g], beta[g]); returns the shape of alpha."""
    alpha = np.asarray(alpha, dtype=np.float64)
    beta = np.asarray(beta, dtype=np.float64)
    if alpha.shape != beta.shape:
        raise CriticLandscapeError(f"alpha {alpha.shape} and beta {beta.shape} differ in shape")
    A, B = alpha.reshape(-1), beta.reshape(-1)
    if _pick_engine(critic, engine) == "mlp":
        out = mlp_plane_loss(critic, plane, A, B, batch)
    else:
        net = TorchCritic(critic)
        if net.n_params != plane.n_params:
            raise CriticLandscapeError(
                f"plane has {plane.n_params} weights, the critic {net.n_params}"
            )
        out = net.losses(
            A.size, lambda g0, g1: plane.points(A[g0:g1], B[g0:g1]), batch, torch_chunk_bytes
        )
    return out.reshape(alpha.shape)


def grid_loss(
    critic: Critic,
    plane: Plane,
    alpha: np.ndarray,
    beta: np.ndarray,
    batch: ReferenceBatch,
    engine: str = "auto",
    torch_chunk_bytes: int = DEFAULT_TORCH_CHUNK_BYTES,
) -> np.ndarray:
    """Loss over the grid alpha (Na,) x beta (Nb,): array (Na, Nb), [i, j] at (alpha_i, beta_j).

    Rows of alpha go in blocks of ~GRID_BLOCK_POINTS points, so that the coordinate arrays stay
    small whatever the grid (the output is the only grid-sized array).
    """
    alpha = np.asarray(alpha, dtype=np.float64).reshape(-1)
    beta = np.asarray(beta, dtype=np.float64).reshape(-1)
    out = np.empty((alpha.size, beta.size))
    rows = max(1, GRID_BLOCK_POINTS // max(1, beta.size))
    for i0 in range(0, alpha.size, rows):
        aa, bb = np.meshgrid(alpha[i0 : i0 + rows], beta, indexing="ij")
        out[i0 : i0 + rows] = plane_loss(critic, plane, aa, bb, batch, engine, torch_chunk_bytes)
    return out


def critic_match_loss(
    critic: Critic,
    weights: np.ndarray,
    batch: ReferenceBatch,
    torch_chunk_bytes: int = DEFAULT_TORCH_CHUNK_BYTES,
) -> np.ndarray:
    """Loss of arbitrary weight vectors (..., P) (not restricted to a plane); shape (...)."""
    net = TorchCritic(critic)
    w = net._check_w(weights)
    flat = w.reshape(-1, net.n_params)
    out = net.losses(flat.shape[0], lambda g0, g1: flat[g0:g1], batch, torch_chunk_bytes)
    return out.reshape(w.shape[:-1])


def plane_hessian(critic: Critic, plane: Plane, batch: ReferenceBatch) -> np.ndarray:
    """Exact (2, 2) Hessian of f(a, b) = L(c + a d1 + b d2) at (0, 0) by torch autograd.

    Units: loss per (plane coordinate)^2.
    """
    import torch

    net = TorchCritic(critic)
    # Copies: the plane's arrays are read-only, which torch warns about.
    c = torch.tensor(plane.center)
    d = torch.tensor(plane.directions)
    x, y, coef = batch_tensors(batch)
    # Reverse-over-reverse (torch.func.hessian's forward mode triggers torch.jit warnings).
    h = torch.autograd.functional.hessian(
        lambda t: net.loss_tensor(c + t @ d, x, y, coef),
        torch.zeros(2, dtype=torch.float64),
        vectorize=True,
    )
    h = h.detach().numpy()
    return 0.5 * (h + h.T)


def full_hessian(critic: Critic, center: np.ndarray, batch: ReferenceBatch) -> np.ndarray:
    """Exact (P, P) Hessian of the critic match loss at ``center`` by torch autograd."""
    import torch

    net = TorchCritic(critic)
    x, y, coef = batch_tensors(batch)
    w = torch.as_tensor(net._check_w(center))
    # Vectorized reverse-over-reverse: ~10x faster here than torch.func.hessian's jacfwd(jacrev).
    h = torch.autograd.functional.hessian(
        lambda v: net.loss_tensor(v, x, y, coef), w, vectorize=True
    )
    h = h.detach().numpy()
    return 0.5 * (h + h.T)


# --------------------------------------------------------------------------------------------
# Grid and landscape dataset
# --------------------------------------------------------------------------------------------


def check_resolution(resolution: Any) -> int:
    """Validate a grid resolution: an odd integer >= 3 (so that the centre is a node)."""
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)):
        raise CriticLandscapeError(f"resolution must be an odd integer >= 3, got {resolution!r}")
    if resolution < 3 or resolution % 2 == 0:
        raise CriticLandscapeError(f"resolution must be an odd integer >= 3, got {resolution}")
    return int(resolution)


def symmetric_axis(half_extent: float, resolution: int) -> np.ndarray:
    """``resolution`` nodes from -half_extent to +half_extent, exactly antisymmetric, 0 in the middle."""
    resolution = check_resolution(resolution)
    axis = half_extent * np.linspace(-1.0, 1.0, resolution)
    axis = 0.5 * (axis - axis[::-1])
    axis[resolution // 2] = 0.0
    return axis


def grid_half_extents(
    path_alpha: np.ndarray,
    path_beta: np.ndarray,
    margin: float = DEFAULT_MARGIN,
    fallback: float = 1.0,
    min_aspect: float = DEFAULT_MIN_ASPECT,
) -> tuple[float, float]:
    """Half-extent per axis: (1 + margin) x max |path coordinate| (the centre counts as 0).

    The shorter axis is raised to at least ``min_aspect`` x the longer one: a path along one
    direction (a diverging run's PCA has explained variance 1.0 and 1e-9) would otherwise give
    a sliver of a grid whose short axis resolves nothing. With no extent at all (a single
    episode), ``fallback`` is used for both axes.
    """
    a = np.asarray(path_alpha, dtype=np.float64)
    b = np.asarray(path_beta, dtype=np.float64)
    ha = float(np.max(np.abs(a[np.isfinite(a)]), initial=0.0)) * (1.0 + margin)
    hb = float(np.max(np.abs(b[np.isfinite(b)]), initial=0.0)) * (1.0 + margin)
    if ha == 0.0 and hb == 0.0:
        return float(fallback), float(fallback)
    floor = min_aspect * max(ha, hb)
    return max(ha, floor), max(hb, floor)


def _check_margin(margin: Any) -> float:
    try:
        m = float(margin)
    except (TypeError, ValueError):
        raise CriticLandscapeError(
            f"margin must be a non-negative number, got {margin!r}"
        ) from None
    if not (math.isfinite(m) and m >= 0):
        raise CriticLandscapeError(f"margin must be a non-negative number, got {margin!r}")
    return m


def _attrs(units: str, long_name: str, **extra: Any) -> dict[str, Any]:
    return {"units": units, "long_name": long_name, **extra}


_LOSS_FORMULA = {
    "si2001": "L(w) = mean_t 1/2 (gamma J_w(reference_input_t) - reference_target_t)^2",
    "semi_gradient": "L(w) = mean_t 1/2 (J_w(reference_prev_input_t) - reference_target_t)^2",
    "residual": (
        "L(w) = mean_t 1/2 (gamma J_w(reference_input_t) - J_w(reference_prev_input_t)"
        " - reference_target_t)^2 (live Bellman residual: both J terms from w, nothing frozen)"
    ),
}
_TARGET_FORMULA = {
    "si2001": "reference_target_t = J_c(reference_prev_input_t) - reference_reward_t, c = center",
    "semi_gradient": (
        "reference_target_t = reference_reward_t + gamma J_c(reference_input_t), c = center;"
        " reference_reward_t at a failure step"
    ),
    "residual": "reference_target_t = -reference_reward_t (no frozen part)",
}
_TARGET_LONG_NAME = {
    "si2001": "frozen TD target (si2001), computed with the centre weights",
    "semi_gradient": "frozen TD target (semi_gradient), computed with the centre weights",
    "residual": "target of the live Bellman residual (residual): -r(t), nothing frozen",
}


def loss_formula(td_form: str) -> str:
    """The loss of ``td_form`` in the landscape file's variable names."""
    _check_td_form(td_form)
    return _LOSS_FORMULA[td_form]


def target_formula(td_form: str) -> str:
    """How ``reference_target`` is made for ``td_form``."""
    _check_td_form(td_form)
    return _TARGET_FORMULA[td_form]


def target_long_name(td_form: str) -> str:
    """``long_name`` of the ``reference_target`` variable for ``td_form``."""
    _check_td_form(td_form)
    return _TARGET_LONG_NAME[td_form]


def compute_landscape(
    critic: Critic,
    plane: Plane,
    batch: ReferenceBatch,
    weights: np.ndarray | None = None,
    episodes: np.ndarray | None = None,
    resolution: int = DEFAULT_RESOLUTION,
    margin: float = DEFAULT_MARGIN,
    half_extent: tuple[float, float] | None = None,
    engine: str = "auto",
    min_aspect: float = DEFAULT_MIN_ASPECT,
) -> xr.Dataset:
    """The landscape dataset of any critic on a plane (the landscape file contract).

    weights: (E, P) recorded weights (the optimization path), episodes: (E,) their labels
    (default 1..E). The grid covers the path with ``margin`` (shorter axis >= ``min_aspect`` x
    the longer, see :func:`grid_half_extents`); give ``half_extent`` (alpha, beta) to fix it
    instead (required when there is no path).
    """
    resolution = check_resolution(resolution)
    margin = _check_margin(margin)
    _pick_engine(critic, engine)
    has_path = weights is not None
    if has_path:
        weights = np.asarray(weights, dtype=np.float64)
        if weights.ndim != 2 or weights.shape[1] != plane.n_params:
            raise CriticLandscapeError(
                f"path weights must have shape (E, {plane.n_params}), got {weights.shape}"
            )
        episodes = np.arange(1, weights.shape[0] + 1) if episodes is None else np.asarray(episodes)
        pa, pb, off = project(plane, weights)
    if half_extent is None:
        if not has_path:
            raise CriticLandscapeError("without path weights, give the grid's half_extent")
        norm = float(np.linalg.norm(plane.center))
        if not (0 <= min_aspect <= 1):
            raise CriticLandscapeError(f"min_aspect must be in [0, 1], got {min_aspect!r}")
        fallback = 0.1 * norm if norm > 0 else 1.0
        ha, hb = grid_half_extents(pa, pb, margin, fallback, min_aspect)
    else:
        ha, hb = (float(v) for v in half_extent)
        if not (ha > 0 and hb > 0 and math.isfinite(ha) and math.isfinite(hb)):
            raise CriticLandscapeError(
                f"half_extent must be two positive numbers, got {half_extent}"
            )
    alpha = symmetric_axis(ha, resolution)
    beta = symmetric_axis(hb, resolution)
    loss = grid_loss(critic, plane, alpha, beta, batch, engine)
    P = plane.n_params
    coords: dict[str, Any] = {
        "alpha": (
            "alpha",
            alpha,
            _attrs("1", "plane coordinate along direction alpha (weight-space units)"),
        ),
        "beta": (
            "beta",
            beta,
            _attrs("1", "plane coordinate along direction beta (weight-space units)"),
        ),
        "axis": ("axis", np.array(["alpha", "beta"]), {"long_name": "plane axis"}),
        "critic_param": (
            "critic_param",
            np.arange(P),
            _attrs("1", "index into the flat critic weight vector"),
        ),
        "sample": ("sample", np.arange(batch.n_samples), _attrs("1", "reference batch sample")),
    }
    if isinstance(critic, MLPSpec):
        coords["critic_param_name"] = (
            "critic_param",
            np.array(critic.param_names()),
            {"long_name": "critic weight label"},
        )
    formula = loss_formula(batch.td_form)
    data: dict[str, Any] = {
        "loss": (("alpha", "beta"), loss, _attrs("1", "critic match loss on the plane", formula=formula)),
        "direction": (("axis", "critic_param"), plane.directions, _attrs("1", "plane directions d1 (alpha), d2 (beta)")),
        "center": (("critic_param",), plane.center, _attrs("1", "critic weights at the plane centre")),
        "reference_input": (
            ("sample", "critic_input"), batch.critic_input,
            _attrs("1", "critic input x(t) whose J(t) the critic cycles update"),
        ),
        "reference_prev_input": (
            ("sample", "critic_input"), batch.prev_critic_input,
            _attrs("1", "critic input that produced J(t-1)"),
        ),
        "reference_target": (
            ("sample",), batch.target,
            _attrs("1", target_long_name(batch.td_form), formula=target_formula(batch.td_form)),
        ),
        "reference_reward": (("sample",), batch.reward, _attrs("1", "reward / stage cost r(t)")),
        "reference_failed": (("sample",), batch.failed, _attrs("1", "1 at a failure step")),
    }  # fmt: skip
    if has_path:
        coords["episode"] = ("episode", episodes, _attrs("1", "training episode (1-based)"))
        finite = np.all(np.isfinite(weights), axis=1)
        path_loss = np.full(weights.shape[0], np.nan)
        if finite.any():
            path_loss[finite] = critic_match_loss(critic, weights[finite], batch)
        on_plane = np.full(weights.shape[0], np.nan)
        if finite.any():
            on_plane[finite] = plane_loss(critic, plane, pa[finite], pb[finite], batch, engine)
        data.update(
            {
                "path_alpha": (("episode",), pa, _attrs("1", "alpha of the episode-end critic weights")),
                "path_beta": (("episode",), pb, _attrs("1", "beta of the episode-end critic weights")),
                "path_loss": (("episode",), path_loss, _attrs("1", "critic match loss of the recorded weights")),
                "path_loss_on_plane": (
                    ("episode",), on_plane, _attrs("1", "critic match loss at the weights' projections on the plane"),
                ),
                "path_offplane": (
                    ("episode",), off, _attrs("1", "Euclidean distance of the recorded weights from the plane"),
                ),
            }
        )  # fmt: skip
    ds = xr.Dataset(data, coords=coords)
    evr = plane.explained_variance_ratio
    ds.attrs.update(
        {
            "gamma": float(batch.gamma),
            "td_form": batch.td_form,
            # landscape_from_run_file records the request (e.g. "auto") and the run's update.
            "td_form_requested": batch.td_form,
            "projection": plane.kind,
            "explained_variance_ratio": None if evr is None else [float(v) for v in evr],
            "direction_seed": -1 if plane.seed is None else int(plane.seed),
            "resolution": resolution,
            "margin": margin,
            "min_aspect": float(min_aspect) if half_extent is None else -1.0,
            "half_extent_alpha": ha,
            "half_extent_beta": hb,
            "loss_center": float(loss[resolution // 2, resolution // 2]),
            "n_samples": batch.n_samples,
            "engine": _pick_engine(critic, engine),
            "loss_formula": formula,
            "directions_orthonormal": int(plane.orthonormal),
            **{k: v for k, v in plane.info.items()},
        }
    )
    if isinstance(critic, MLPSpec):
        ds.attrs["critic_spec"] = json.dumps(critic.to_dict())
    return ds


# --------------------------------------------------------------------------------------------
# Run files
# --------------------------------------------------------------------------------------------


def _spec_from_attr(ds: xr.Dataset, where: str) -> MLPSpec:
    try:
        spec = MLPSpec(**json_attr(ds, "critic_spec"))
    except CriticLandscapeError as exc:
        raise CriticLandscapeError(f"{where}: {exc}") from None
    except (TypeError, ValueError) as exc:
        raise CriticLandscapeError(
            f"{where}: attribute 'critic_spec' is not a valid MLPSpec ({exc})"
        ) from None
    return spec


def resolve_episode(ds: xr.Dataset, episode: Any, where: str = "run file") -> int:
    """Turn ``final``, ``mid``, an int or a numeric string into a recorded episode number."""
    if isinstance(episode, str) and episode in ("final", "mid"):
        key = f"{episode}_episode"
        if key not in ds.attrs:
            raise CriticLandscapeError(f"{where}: attribute {key!r} missing")
        ep = int(ds.attrs[key])
    else:
        try:
            ep = (
                int(str(episode).strip())
                if not isinstance(episode, (int, np.integer))
                else int(episode)
            )
        except ValueError:
            raise CriticLandscapeError(
                f"episode must be 'final', 'mid' or an integer, got {episode!r}"
            ) from None
        if isinstance(episode, bool):
            raise CriticLandscapeError(
                f"episode must be 'final', 'mid' or an integer, got {episode!r}"
            )
    recorded = json_attr(ds, "recorded_episodes") if "recorded_episodes" in ds.attrs else None
    rec_eps = np.unique(ds["record_episode"].values)
    if ep not in set(ds["episode"].values.tolist()):
        raise CriticLandscapeError(
            f"{where}: episode {ep} is not in the run (episodes 1..{int(ds['episode'].values.max())})"
        )
    if ep not in set(rec_eps.tolist()) or (recorded is not None and ep not in recorded):
        shown = recorded if recorded is not None else rec_eps.tolist()
        raise CriticLandscapeError(
            f"{where}: episode {ep} was not recorded (recorded episodes: {shown})"
        )
    return ep


def _gamma_of(ds: xr.Dataset, where: str) -> float:
    config = json_attr(ds, "config") if "config" in ds.attrs else None
    if isinstance(config, dict) and "gamma" in config:
        return float(config["gamma"])
    if "gamma" in ds.attrs:
        return float(ds.attrs["gamma"])
    raise CriticLandscapeError(f"{where}: no gamma in the 'config' attribute")


def run_reference_batch(
    ds: xr.Dataset, episode: int, spec: MLPSpec, center: np.ndarray, td_form: str
) -> tuple[ReferenceBatch, np.ndarray, int]:
    """The reference batch of a recorded episode of a run; also its step indices and drop count.

    Rows are ordered by ``record_t``; rows with non-finite entries are dropped (counted).
    """
    rec = ds["record_episode"].values == episode
    order = np.flatnonzero(rec)
    if "record_t" in ds:
        order = order[np.argsort(ds["record_t"].values[order], kind="stable")]
    x = ds["record_critic_input"].transpose("record", ...).values[order]
    xp = ds["record_prev_critic_input"].transpose("record", ...).values[order]
    r = ds["record_reward"].values[order]
    f = ds["record_failed"].values[order]
    t = ds["record_t"].values[order] if "record_t" in ds else np.arange(order.size)
    if x.ndim != 2 or x.shape[1] != spec.n_in or xp.shape != x.shape:
        raise CriticLandscapeError(
            f"run file: record_critic_input has shape {x.shape[1:]} per step, the critic takes {spec.n_in} inputs"
        )
    keep = np.all(np.isfinite(x), axis=1) & np.all(np.isfinite(xp), axis=1) & np.isfinite(r)
    if not keep.any():
        raise CriticLandscapeError(f"run file: episode {episode} has no finite recorded steps")
    gamma = _gamma_of(ds, "run file")
    batch = reference_batch(spec, center, x[keep], xp[keep], r[keep], f[keep], gamma, td_form)
    return batch, t[keep], int((~keep).sum())


def make_plane(
    projection: str,
    spec: MLPSpec | Any,
    center: np.ndarray,
    trajectory: np.ndarray,
    batch: ReferenceBatch | None = None,
    seed: int = 0,
) -> Plane:
    """The plane named ``projection`` (pca, random, filter, hessian) through ``center``."""
    if projection == "pca":
        return pca_plane(trajectory, center)
    if projection == "random":
        return random_plane(center, seed)
    if projection == "filter":
        return filter_plane(center, param_shapes(spec) if isinstance(spec, MLPSpec) else spec, seed)
    if projection == "hessian":
        if batch is None:
            raise CriticLandscapeError("the hessian projection needs the reference batch")
        return hessian_plane(center, full_hessian(spec, center, batch))
    raise CriticLandscapeError(
        f"unknown projection {projection!r} (known: {', '.join(PROJECTIONS)})"
    )


def landscape_from_run_file(
    run_path: str | Path,
    projection: str,
    episode: Any = "final",
    resolution: int = DEFAULT_RESOLUTION,
    seed: int = 0,
    td_form: str = "auto",
    margin: float = DEFAULT_MARGIN,
    engine: str = "auto",
    records: Sequence[str | Path] = (),
) -> xr.Dataset:
    """Landscape of a run's critic: the plane from the whole trajectory, centred on ``episode``.

    episode: ``final``, ``mid`` or a recorded episode number (int or numeric string). The
    reference batch is that episode's recorded steps, its targets frozen with that episode's
    end weights; a non-final episode is a snapshot (paper Section 4.5) on the same PCA axes.
    td_form: ``auto`` (the frozen-target form of the run's critic_update, see
    :func:`resolve_td_form`) or a form of TD_FORMS. records: record files
    (:func:`critic_landscape.training.record_episodes`) whose episodes are added to the run's.
    """
    if projection not in PROJECTIONS:
        raise CriticLandscapeError(
            f"unknown projection {projection!r} (known: {', '.join(PROJECTIONS)})"
        )
    check_td_form_request(td_form)
    resolution = check_resolution(resolution)
    margin = _check_margin(margin)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise CriticLandscapeError(f"seed must be a non-negative integer, got {seed!r}")
    if engine not in ENGINES:
        raise CriticLandscapeError(f"unknown engine {engine!r} (known: {', '.join(ENGINES)})")
    ds = open_checked(run_path, kind="run", required=RUN_REQUIRED, what="run file")
    if records:
        from .training import open_records, with_records

        ds = with_records(ds, [open_records(p) for p in records])
    where = f"run file {run_path}"
    spec = _spec_from_attr(ds, where)
    critic_update = critic_update_of(ds, where)
    resolved = resolve_td_form(td_form, critic_update)
    ep = resolve_episode(ds, episode, where)
    weights = ds["critic_weights"].transpose("episode", ...).values.astype(np.float64)
    if weights.ndim != 2 or weights.shape[1] != spec.n_params:
        raise CriticLandscapeError(
            f"{where}: critic_weights has {weights.shape[1:]} weights per episode, critic_spec needs {spec.n_params}"
        )
    episodes = ds["episode"].values
    center = weights[int(np.flatnonzero(episodes == ep)[0])]
    if not np.all(np.isfinite(center)):
        raise CriticLandscapeError(
            f"{where}: the critic weights of episode {ep} are not finite (diverged run)"
        )
    batch, t, dropped = run_reference_batch(ds, ep, spec, center, resolved)
    plane = make_plane(projection, spec, center, weights, batch, seed)
    out = compute_landscape(
        spec, plane, batch, weights, episodes, resolution, margin, engine=engine
    )
    out = out.assign_coords(
        reference_t=(
            "sample",
            t,
            _attrs("1", "step index of the sample within its episode (0-based)"),
        )
    )
    if "critic_input" in ds.coords and ds.sizes.get("critic_input") == out.sizes["critic_input"]:
        out = out.assign_coords(critic_input=ds["critic_input"].values.astype(str))
    out.attrs.update(
        {
            "td_form_requested": td_form,
            "critic_update": critic_update,
            "reference_episode": ep,
            "reference_episode_label": str(episode),
            "system": ds.attrs.get("system", "unknown"),
            "model": ds.attrs.get("model", "unknown"),
            "seed": int(ds.attrs.get("seed", -1)),
            "samples_dropped": dropped,
            "run_file": str(run_path),
            "final_episode": int(ds.attrs.get("final_episode", episodes.max())),
        }
    )
    return out


def write_landscape(ds: xr.Dataset, path: str | Path) -> Path:
    """Write a landscape dataset atomically (``critic_landscape_kind = "landscape"``)."""
    title = f"critic match loss landscape ({ds.attrs.get('system', 'critic')}, {ds.attrs.get('projection', '?')} plane)"
    return write_netcdf(ds, path, kind="landscape", title=title)


def open_landscape(path: str | Path) -> xr.Dataset:
    """Open a landscape file written by :func:`write_landscape`, checked."""
    return open_checked(
        path,
        kind="landscape",
        required=("loss", "alpha", "beta", "direction", "center"),
        what="landscape file",
    )


def batch_from_landscape(ds: xr.Dataset) -> ReferenceBatch:
    """The reference batch stored in a landscape dataset (targets as stored), any td_form.

    Files written before the residual form have td_form ``si2001`` or ``semi_gradient``.
    """
    if "td_form" not in ds.attrs:
        raise CriticLandscapeError("landscape lacks the attribute 'td_form'")
    td_form = str(ds.attrs["td_form"])
    _check_td_form(td_form)
    need = [
        "reference_input",
        "reference_prev_input",
        "reference_target",
        "reference_reward",
        "reference_failed",
    ]
    missing = [n for n in need if n not in ds.variables]
    if missing:
        raise CriticLandscapeError(f"landscape lacks {', '.join(missing)}")
    return ReferenceBatch(
        critic_input=np.ascontiguousarray(
            ds["reference_input"].transpose("sample", ...).values, dtype=np.float64
        ),
        prev_critic_input=np.ascontiguousarray(
            ds["reference_prev_input"].transpose("sample", ...).values, dtype=np.float64
        ),
        reward=ds["reference_reward"].values.astype(np.float64),
        failed=ds["reference_failed"].values.astype(np.int8),
        target=ds["reference_target"].values.astype(np.float64),
        gamma=float(ds.attrs["gamma"]),
        td_form=td_form,
    )


def plane_from_landscape(ds: xr.Dataset) -> Plane:
    """The plane stored in a landscape dataset."""
    direction = ds["direction"]
    if "axis" in direction.coords and direction["axis"].dtype.kind in "UO":
        direction = direction.sel(axis=["alpha", "beta"])
    d = direction.transpose("axis", "critic_param").values
    return Plane(
        center=ds["center"].values, directions=d, kind=str(ds.attrs.get("projection", "custom"))
    )
