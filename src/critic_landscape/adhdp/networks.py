"""One-hidden-layer MLPs with the flat parameter layout shared by numba kernels and torch, and
the layer stacks of stable-baselines3 critics (StackSpec).

Layout (docs/design.md section 4): the order of
``torch.nn.Sequential(Linear(n_in, n_hidden), Act, Linear(n_hidden, n_out)).parameters()``:
W1 (n_hidden x n_in, row-major), b1 (n_hidden), W2 (n_out x n_hidden, row-major), b2 (n_out);
biases only where ``bias`` is true. ``torch.nn.utils.vector_to_parameters`` loads a recorded
vector into :func:`torch_module`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

ACTIVATIONS = ("bipolar", "tanh")
OUTPUTS = ("linear", "bipolar", "tanh")


@dataclass(frozen=True)
class MLPSpec:
    """Shape of a one-hidden-layer MLP.

    activation: hidden-layer function, ``bipolar`` = (1 - e^-q)/(1 + e^-q) = tanh(q/2)
    (the paper's appendix) or ``tanh``. output: ``linear`` (critic) or a squashing function
    (actor).
    """

    n_in: int
    n_hidden: int
    n_out: int = 1
    bias: bool = False
    activation: str = "bipolar"
    output: str = "linear"

    def __post_init__(self) -> None:
        if self.activation not in ACTIVATIONS:
            raise ValueError(
                f"unknown activation {self.activation!r}, expected one of {ACTIVATIONS}"
            )
        if self.output not in OUTPUTS:
            raise ValueError(f"unknown output {self.output!r}, expected one of {OUTPUTS}")

    @property
    def n_params(self) -> int:
        n = self.n_hidden * self.n_in + self.n_out * self.n_hidden
        if self.bias:
            n += self.n_hidden + self.n_out
        return n

    def offsets(self) -> dict[str, tuple[int, int]]:
        """Start and stop of each block in the flat vector: W1, b1, W2, b2."""
        out: dict[str, tuple[int, int]] = {}
        i = 0
        blocks = [("W1", self.n_hidden * self.n_in)]
        if self.bias:
            blocks.append(("b1", self.n_hidden))
        blocks.append(("W2", self.n_out * self.n_hidden))
        if self.bias:
            blocks.append(("b2", self.n_out))
        for name, size in blocks:
            out[name] = (i, i + size)
            i += size
        return out

    def param_names(self) -> list[str]:
        """A readable label per flat parameter, e.g. ``W1[2,0]``, ``b2[0]``."""
        names: list[str] = []
        shapes = {
            "W1": (self.n_hidden, self.n_in),
            "b1": (self.n_hidden,),
            "W2": (self.n_out, self.n_hidden),
            "b2": (self.n_out,),
        }
        for block in self.offsets():
            shape = shapes[block]
            for idx in np.ndindex(*shape):
                names.append(f"{block}[{','.join(map(str, idx))}]")
        return names

    def to_dict(self) -> dict:
        return asdict(self)


def unflatten(
    spec: MLPSpec, w: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Split a flat vector (..., n_params) into W1 (..., h, n_in), b1 (..., h), W2, b2.

    Missing biases come back as zeros so that callers need no special case.
    """
    w = np.asarray(w)
    if w.shape[-1] != spec.n_params:
        raise ValueError(f"expected {spec.n_params} parameters, got {w.shape[-1]}")
    lead = w.shape[:-1]
    off = spec.offsets()
    a, b = off["W1"]
    W1 = w[..., a:b].reshape(*lead, spec.n_hidden, spec.n_in)
    a, b = off["W2"]
    W2 = w[..., a:b].reshape(*lead, spec.n_out, spec.n_hidden)
    if spec.bias:
        b1 = w[..., slice(*off["b1"])]
        b2 = w[..., slice(*off["b2"])]
    else:
        b1 = np.zeros((*lead, spec.n_hidden), dtype=w.dtype)
        b2 = np.zeros((*lead, spec.n_out), dtype=w.dtype)
    return W1, b1, W2, b2


def flatten(spec: MLPSpec, W1, b1, W2, b2) -> np.ndarray:
    """Inverse of :func:`unflatten` for a single network."""
    parts = [np.ravel(W1)]
    if spec.bias:
        parts.append(np.ravel(b1))
    parts.append(np.ravel(W2))
    if spec.bias:
        parts.append(np.ravel(b2))
    return np.concatenate(parts).astype(np.float64)


def _act(name: str, q: np.ndarray) -> np.ndarray:
    if name == "bipolar":
        return np.tanh(0.5 * q)
    if name == "tanh":
        return np.tanh(q)
    return q


def forward(spec: MLPSpec, w: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Network output for one weight vector w (n_params,) and inputs x (batch, n_in)."""
    W1, b1, W2, b2 = unflatten(spec, np.asarray(w, dtype=np.float64))
    h = _act(spec.activation, np.asarray(x, dtype=np.float64) @ W1.T + b1)
    return _act(spec.output, h @ W2.T + b2)


def torch_module(spec: MLPSpec | StackSpec, dtype=None):
    """The torch twin of the network: Sequential(Linear, Act, Linear[, Act]) for an MLPSpec."""
    import torch
    from torch import nn

    dtype = dtype or torch.float64
    if isinstance(spec, StackSpec):
        return _stack_module(spec, dtype)

    class Bipolar(nn.Module):
        """(1 - e^-q)/(1 + e^-q) = tanh(q / 2)."""

        def forward(self, q):
            return torch.tanh(0.5 * q)

    def act(name):
        return {"bipolar": Bipolar, "tanh": nn.Tanh}[name]()

    layers = [nn.Linear(spec.n_in, spec.n_hidden, bias=spec.bias), act(spec.activation)]
    layers.append(nn.Linear(spec.n_hidden, spec.n_out, bias=spec.bias))
    if spec.output != "linear":
        layers.append(act(spec.output))
    return nn.Sequential(*layers).to(dtype)


STACK_ACTIVATIONS = ("relu", "tanh", "elu", "leaky_relu", "silu", "gelu")


@dataclass(frozen=True)
class StackSpec:
    """A stack of Linear layers with one hidden activation (stable-baselines3's ``create_mlp``),
    optionally ``heads`` such stacks side by side (a twin critic).

    sizes: layer widths (n_in, hidden..., n_out), n_in the head's input (observation and action
    for a Q head). Flat layout: each head's ``nn.Sequential(...).parameters()`` order (weight
    (out x in, row-major), then bias, layer by layer), head after head, as
    ``parameters_to_vector`` of SB3's ``critic.q_networks`` gives.

    With ``heads`` > 1 the module takes one extra input column, the head index h in {0, ..,
    heads - 1}, and returns Q_h(x) for each row: the rows of every head together make one batch,
    so that the mean of the heads' match losses is one loss over the stacked rows.
    """

    sizes: tuple[int, ...]
    activation: str = "relu"
    heads: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "sizes", tuple(int(n) for n in self.sizes))
        if len(self.sizes) < 2 or min(self.sizes) < 1:
            raise ValueError(f"a layer stack needs >= 2 positive sizes, got {self.sizes}")
        if self.activation not in STACK_ACTIVATIONS:
            raise ValueError(
                f"unknown activation {self.activation!r}, expected one of {STACK_ACTIVATIONS}"
            )
        if int(self.heads) < 1:
            raise ValueError(f"heads must be >= 1, got {self.heads}")

    @property
    def n_in(self) -> int:
        """Module input width: the head's inputs, plus the head column if heads > 1."""
        return self.sizes[0] + (1 if self.heads > 1 else 0)

    @property
    def n_out(self) -> int:
        return self.sizes[-1]

    @property
    def head_params(self) -> int:
        return sum(a * b + b for a, b in zip(self.sizes[:-1], self.sizes[1:], strict=False))

    @property
    def n_params(self) -> int:
        return self.heads * self.head_params

    def param_shapes(self) -> list[tuple[int, ...]]:
        """Shapes of the flat vector's blocks, in order: weight (out, in) and bias (out,) of each
        layer, head after head."""
        layers = list(zip(self.sizes[:-1], self.sizes[1:], strict=False))
        return [s for _ in range(self.heads) for a, b in layers for s in ((b, a), (b,))]

    def head(self) -> StackSpec:
        """The spec of one head."""
        return replace(self, heads=1)

    def to_dict(self) -> dict:
        return {"sizes": list(self.sizes), "activation": self.activation, "heads": self.heads}


def network_spec(fields: dict) -> MLPSpec | StackSpec:
    """The spec a JSON dict describes: a StackSpec if it has ``sizes``, else an MLPSpec."""
    return StackSpec(**fields) if "sizes" in fields else MLPSpec(**fields)


def _stack_module(spec: StackSpec, dtype):
    import torch
    from torch import nn

    act = {
        "relu": nn.ReLU,
        "tanh": nn.Tanh,
        "elu": nn.ELU,
        "leaky_relu": nn.LeakyReLU,
        "silu": nn.SiLU,
        "gelu": nn.GELU,
    }[spec.activation]

    def stack():
        layers: list = []
        for i, (a, b) in enumerate(zip(spec.sizes[:-1], spec.sizes[1:], strict=False)):
            layers.append(nn.Linear(a, b))
            if i < len(spec.sizes) - 2:
                layers.append(act())
        return nn.Sequential(*layers)

    if spec.heads == 1:
        return stack().to(dtype)

    class Heads(nn.Module):
        """Q_h(x) per row, h the last input column (see StackSpec)."""

        def __init__(self) -> None:
            super().__init__()
            self.q_networks = nn.ModuleList(stack() for _ in range(spec.heads))

        def forward(self, x):
            h = x[:, -1]
            parts, rows = [], []
            for k, net in enumerate(self.q_networks):
                idx = torch.nonzero(h == k).reshape(-1)
                parts.append(net(x[idx, :-1]))
                rows.append(idx)
            # Back to the input's row order, whatever order the heads' rows came in.
            order = torch.argsort(torch.cat(rows))
            return torch.cat(parts)[order]

    return Heads().to(dtype)


def load_vector(module, w: np.ndarray):
    """Copy a flat vector into a torch module's parameters (in place) and return it."""
    import torch

    p0 = next(module.parameters())
    torch.nn.utils.vector_to_parameters(
        torch.as_tensor(np.asarray(w), dtype=p0.dtype, device=p0.device), module.parameters()
    )
    return module
