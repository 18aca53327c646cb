"""The reference batch of a landscape and the TD forms of its loss (paper Section 2.1).

A reference batch is every step of one recorded episode, frozen together with its targets. The
critic match loss of weights w is

    L(w) = mean_t 1/2 (a J_w(x_t) + b J_w(xprev_t) - y_t)^2

with the coefficients (a, b) and the targets y_t of ``td_form`` (:class:`ReferenceBatch`): the
frozen-target forms have one J term and targets computed once with the centre weights; the
live Bellman residual has both terms and nothing frozen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from critic_landscape import CriticLandscapeError
from critic_landscape.files.io import json_attr

TD_FORMS = ("si2001", "semi_gradient", "residual")
# The off-policy critic match loss (docs/offpolicy.md): a fixed replay batch whose targets were
# precomputed when it was sampled (landscape.offpolicy); no ADHDP episode makes one.
REPLAY_FORM = "replay"
# Every form a landscape file may hold.
FILE_FORMS = (*TD_FORMS, REPLAY_FORM)
# What a caller may ask for: a form, or "auto" (the frozen-target form of the run's update).
TD_FORM_REQUESTS = ("auto", *TD_FORMS)
# The trainer's critic update forms (training setting critic_update) and the td_form "auto"
# picks for each: the paper's frozen-target loss in the run's own direction (backward for the
# two forms whose error is gamma J(t) - (J(t-1) - r(t)), forward for TD(0)).
AUTO_TD_FORM = {"si2001": "si2001", "residual": "si2001", "td0": "semi_gradient"}
# A run file whose config has no critic_update was made before the setting existed.
DEFAULT_CRITIC_UPDATE = "si2001"

Critic = Any  # an MLPSpec or a torch.nn.Module mapping (N, n_in) -> (N,) or (N, 1)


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
    * ``replay``: (1, 0), y_t precomputed from the target critics and the policy when the replay
      batch was sampled (off-policy: critic_input is [s, a], failed the done flag).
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

    @classmethod
    def from_targets(cls, inputs: Any, targets: Any, gamma: float = 1.0) -> ReferenceBatch:
        """A fixed batch of critic inputs (N, n_in) and precomputed targets y (N,) (td_form
        ``replay``): the loss of critic weights w is ``mean_i 1/2 (Q_w(x_i) - y_i)^2``, the
        critic loss of any Q(s, a) learner (x_i = [s_i, a_i]) or any regression. gamma is
        only recorded (the targets hold it already)."""
        x = np.ascontiguousarray(np.asarray(inputs, dtype=np.float64))
        y = np.asarray(targets, dtype=np.float64).reshape(-1)
        if x.ndim != 2 or x.shape[0] != y.size or y.size == 0:
            raise CriticLandscapeError(
                f"inputs must be (N, n_in) and targets (N,) with N >= 1, got {x.shape} and {y.shape}"
            )
        if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
            raise CriticLandscapeError("inputs and targets must be finite")
        zeros = np.zeros(y.size)
        return cls(x, x, zeros, zeros.astype(np.int8), y, float(gamma), REPLAY_FORM)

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
        if self.td_form == REPLAY_FORM:
            return 1.0, 0.0
        raise CriticLandscapeError(
            f"unknown td_form {self.td_form!r} (known: {', '.join(FILE_FORMS)})"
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


def check_td_form(td_form: str) -> None:
    """Raise unless ``td_form`` is a concrete form of TD_FORMS or the off-policy ``replay``."""
    if td_form not in FILE_FORMS:
        hint = (
            " ('auto' needs the run's critic_update: resolve_td_form)" if td_form == "auto" else ""
        )
        raise CriticLandscapeError(
            f"unknown td_form {td_form!r} (known: {', '.join(FILE_FORMS)}){hint}"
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


def critic_update_of(ds: Any, where: str = "run file") -> str:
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


_LOSS_FORMULA = {
    "si2001": "L(w) = mean_t 1/2 (gamma J_w(reference_input_t) - reference_target_t)^2",
    "semi_gradient": "L(w) = mean_t 1/2 (J_w(reference_prev_input_t) - reference_target_t)^2",
    "residual": (
        "L(w) = mean_t 1/2 (gamma J_w(reference_input_t) - J_w(reference_prev_input_t)"
        " - reference_target_t)^2 (live Bellman residual: both J terms from w, nothing frozen)"
    ),
    "replay": "L(w) = mean_t 1/2 (Q_w(reference_input_t) - reference_target_t)^2, reference_input = [s, a]",
}
_TARGET_FORMULA = {
    "si2001": "reference_target_t = J_c(reference_prev_input_t) - reference_reward_t, c = center",
    "semi_gradient": (
        "reference_target_t = reference_reward_t + gamma J_c(reference_input_t), c = center;"
        " reference_reward_t at a failure step"
    ),
    "residual": "reference_target_t = -reference_reward_t (no frozen part)",
    "replay": (
        "reference_target_t = r_t + gamma (1 - done_t) (min_j Q_targ,j(s'_t, a'_t) - alpha log pi(a'_t|s'_t)),"
        " a'_t ~ pi(.|s'_t) drawn once (SAC; TD3 and DDPG: their own targets), precomputed when the replay batch was sampled"
    ),
}
_TARGET_LONG_NAME = {
    "si2001": "frozen TD target (si2001), computed with the centre weights",
    "semi_gradient": "frozen TD target (semi_gradient), computed with the centre weights",
    "residual": "target of the live Bellman residual (residual): -r(t), nothing frozen",
    "replay": "off-policy critic target, precomputed from the target critics and the policy",
}


def loss_formula(td_form: str) -> str:
    """The loss of ``td_form`` in the landscape file's variable names."""
    check_td_form(td_form)
    return _LOSS_FORMULA[td_form]


def target_formula(td_form: str) -> str:
    """How ``reference_target`` is made for ``td_form``."""
    check_td_form(td_form)
    return _TARGET_FORMULA[td_form]


def target_long_name(td_form: str) -> str:
    """``long_name`` of the ``reference_target`` variable for ``td_form``."""
    check_td_form(td_form)
    return _TARGET_LONG_NAME[td_form]
