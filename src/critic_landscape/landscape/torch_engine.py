"""The generic torch engine: the critic match loss of any ``torch.nn.Module`` critic.

``torch.func.functional_call`` vmapped over a chunk of grid points; chunks (over grid points
and, if needed, samples) are sized from the module's activation footprint, so that memory
stays bounded whatever the grid or batch. Exact Hessians by autograd. torch is imported only
when one of these is called: the MLP engines do without it.
"""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.adhdp.networks import MLPSpec, StackSpec, torch_module
from critic_landscape.landscape.batch import Critic, ReferenceBatch
from critic_landscape.landscape.projection import Plane

# Bytes of activations one torch chunk may hold (a few temporaries of this size live at once);
# 8 MB measured fastest among 0.5-128 MB for the spacecraft critic on the reference machine.
DEFAULT_TORCH_CHUNK_BYTES = 8 * 1024**2


# A grid evaluation shows a progress bar above this many multiply-adds (grid points x samples
# x weights: a 51 x 51 grid of a 256 x 256 head on 4096 samples is 7e11, about a minute).
PROGRESS_MIN_WORK = 1e10
# Set (to anything) to silence the bars: ``critic-landscape --quiet`` does.
QUIET_ENV = "CRITIC_LANDSCAPE_QUIET"


def progress_bar(points: int, work_per_point: float, desc: str = "landscape grid"):
    """A tqdm bar over grid points for long evaluations; silent under CRITIC_LANDSCAPE_QUIET and
    when stderr is no terminal (tqdm's ``disable=None``: the pipeline's logs get no bars)."""
    import os

    from tqdm import tqdm

    quiet = bool(os.environ.get(QUIET_ENV)) or points * work_per_point < PROGRESS_MIN_WORK
    return tqdm(total=points, desc=desc, unit="point", disable=True if quiet else None)


def batch_tensors(batch: ReferenceBatch):
    """(x (K, N, n_in), y (N,), coefficients (K,)) torch tensors/floats of a batch's K J terms."""
    import torch

    coef = tuple(float(c) for c, _ in batch.terms)
    x = torch.as_tensor(np.stack([xi for _, xi in batch.terms]))
    return x, torch.as_tensor(batch.target), coef


def chunk_shape(
    per_sample_bytes: int, n_samples: int, n_params: int, budget_bytes: int
) -> tuple[int, int]:
    """(weight vectors, samples) per chunk: as many samples as the budget holds for one weight
    vector, then as many weight vectors (at most 4096) as fit beside their activations."""
    samples = int(min(n_samples, max(1, budget_bytes // per_sample_bytes)))
    points = int(max(1, min(4096, budget_bytes // (per_sample_bytes * samples + 8 * n_params))))
    return points, samples


class TorchCritic:
    """A float64 torch twin of a critic with a flat-vector functional interface.

    critic: an MLPSpec (its :func:`~critic_landscape.adhdp.networks.torch_module`) or any
    ``nn.Module`` (deep-copied and cast to float64). The flat layout is the order of
    ``module.parameters()``, as for ``torch.nn.utils.vector_to_parameters``.
    """

    def __init__(self, critic: Critic) -> None:
        import torch

        if isinstance(critic, (MLPSpec, StackSpec)):
            module = torch_module(critic, torch.float64)
        elif isinstance(critic, torch.nn.Module):
            module = copy.deepcopy(critic).to(torch.float64)
        else:
            raise CriticLandscapeError(
                f"a critic must be an MLPSpec, a StackSpec or a torch.nn.Module, got {type(critic).__name__}"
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

    def check_weights(self, w: np.ndarray) -> np.ndarray:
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

        w = self.check_weights(w)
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
        return chunk_shape(per_sample, n_samples, self.n_params, budget_bytes)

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
        with torch.no_grad(), progress_bar(n_points, n * self.n_params) as bar:
            for g0 in range(0, n_points, points):
                bar.update(min(n_points, g0 + points) - g0)
                g1 = min(n_points, g0 + points)
                w = torch.as_tensor(self.check_weights(weights_of(g0, g1)))
                acc = torch.zeros(g1 - g0, dtype=torch.float64)
                for s0 in range(0, n, samples):
                    s1 = min(n, s0 + samples)
                    if points == 1:
                        # One weight vector per chunk (a wide critic): vmap over a batch of one
                        # makes each Linear a bmm plus a separate bias add, the plain call one
                        # addmm: 42 -> 52 GFLOP/s for a 256 x 256 head, the same losses to the
                        # last bit or two (benchmarks/offpolicy_engine.py).
                        acc += self._sse(w[0], x_all[:, s0:s1], y_all[s0:s1], coef)
                    else:
                        acc += batched(w, x_all[:, s0:s1], y_all[s0:s1])
                sse[g0:g1] = acc.numpy()
        return sse / (2.0 * n)


def torch_plane_hessian(critic: Critic, plane: Plane, batch: ReferenceBatch) -> np.ndarray:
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


def torch_full_hessian(critic: Critic, center: np.ndarray, batch: ReferenceBatch) -> np.ndarray:
    """Exact (P, P) Hessian of the critic match loss at ``center`` by torch autograd."""
    import torch

    net = TorchCritic(critic)
    x, y, coef = batch_tensors(batch)
    w = torch.as_tensor(net.check_weights(center))
    # Vectorized reverse-over-reverse: ~10x faster here than torch.func.hessian's jacfwd(jacrev).
    h = torch.autograd.functional.hessian(
        lambda v: net.loss_tensor(v, x, y, coef), w, vectorize=True
    )
    h = h.detach().numpy()
    return 0.5 * (h + h.T)
