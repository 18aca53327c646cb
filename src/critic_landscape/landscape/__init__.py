"""Critic match loss landscapes: planes, reference batches and TD forms, engines, indices.

The public names of the subpackage are importable from here (``from
critic_landscape.landscape import compute_landscape``); they are loaded on first use, so that
importing one submodule (the indices step imports ``landscape.indices``) loads nothing else.
"""

from __future__ import annotations

import importlib
from typing import Any

_HOME = {
    "AUTO_TD_FORM": "batch",
    "Critic": "batch",
    "DEFAULT_CRITIC_UPDATE": "batch",
    "ReferenceBatch": "batch",
    "TD_FORMS": "batch",
    "TD_FORM_REQUESTS": "batch",
    "check_td_form": "batch",
    "check_td_form_request": "batch",
    "critic_update_of": "batch",
    "loss_formula": "batch",
    "reference_batch": "loss",
    "resolve_td_form": "batch",
    "target_formula": "batch",
    "target_long_name": "batch",
    "DEFAULT_TORCH_CHUNK_BYTES": "torch_engine",
    "TorchCritic": "torch_engine",
    "batch_tensors": "torch_engine",
    "torch_full_hessian": "torch_engine",
    "torch_plane_hessian": "torch_engine",
    "MLP_BLOCK_BYTES": "mlp_engine",
    "mlp_plane_loss": "mlp_engine",
    "ACT_SCALE": "mlp_numpy",
    "CHUNK_FLOATS": "mlp_numpy",
    "hidden_preactivations": "mlp_numpy",
    "mlp_parts": "mlp_numpy",
    "mlp_plane_hessian": "mlp_numpy",
    "mlp_weight_loss": "mlp_numpy",
    "numpy_plane_loss": "mlp_numpy",
    "ENGINES": "loss",
    "GRID_BLOCK_POINTS": "loss",
    "NUMBA_WORK": "loss",
    "check_engine": "loss",
    "critic_match_loss": "loss",
    "full_hessian": "loss",
    "grid_loss": "loss",
    "grid_work": "loss",
    "pick_engine": "loss",
    "plane_hessian": "loss",
    "plane_loss": "loss",
    "DEFAULT_MARGIN": "grid",
    "DEFAULT_MIN_ASPECT": "grid",
    "DEFAULT_RESOLUTION": "grid",
    "check_margin": "grid",
    "check_resolution": "grid",
    "grid_half_extents": "grid",
    "symmetric_axis": "grid",
    "batch_from_landscape": "dataset",
    "compute_landscape": "dataset",
    "landscape_data": "dataset",
    "plane_from_landscape": "dataset",
    "landscape_data_from_run_file": "run_landscape",
    "make_plane": "run_landscape",
    "offpolicy_landscape_data": "run_landscape",
    "run_reference_batch": "run_landscape",
    "FILTER_BIAS_RULES": "projection",
    "PROJECTIONS": "projection",
    "Plane": "projection",
    "directions_plane": "projection",
    "filter_plane": "projection",
    "hessian_plane": "projection",
    "param_shapes": "projection",
    "pca_plane": "projection",
    "project": "projection",
    "random_plane": "projection",
}


def __getattr__(name: str) -> Any:
    module = _HOME.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


def __dir__() -> list[str]:
    return sorted(_HOME)
