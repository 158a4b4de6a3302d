"""Norm-optimal ILC (Amann, Owens, Rogers 1996) on the identified lifted model of ``BRHL/Track-v0``.

The learning gain is computed from the model instead of being tuned. With the current-cycle feedback
of :class:`brhl_baselines.ilc.OpenClosedILC` closed around the plant, the lifted model maps the feed-forward
f (N m) to the bionic angles through T = P H^-1 (:meth:`brhl_baselines.lifted.LiftedILC.feedforward_map`).
Each trial's update minimizes the model's prediction of the next error plus the input change::

    f_{k+1} = argmin ||e_{k+1}||_Qw^2 + ||f_{k+1} - f_k||_Rw^2,   e_{k+1} = e_k - T (f_{k+1} - f_k)
            = f_k + L e_k,   L = (Rw + T' Qw T)^-1 T' Qw          (Amann, Owens, Rogers 1996)

so that on a linear plant e_{k+1} = (I - T L) e_k, which contracts every error mode of T: along the
mode of singular value s, by Rw / (Rw + Qw s^2) per trial (Qw = q I, Rw = r I).

Robustness to the gap between the identified model and the plant: the feedback loop inside the model
and a zero-phase Q-filter on the learned input, not re-identification. The model is linearized about
the computed-torque trial, close to every converged trial, so what remains is the gap in the model's
fast modes, which the filter keeps from being learned: under the leaderboard's plant mismatch, learning
without it wanders from trial to trial and with it settles (``python benchmarks/studies/tuning/design_ilc.py``
measures both). Re-identifying would cost some 240 trials' worth of simulation each time, and it would
need the plant's state to be saved and restored, which a real prosthesis cannot do.

The design (the lifted feedback map and the gain L) depends only on the model's arrays and the
configuration; it is computed once per process for each pair (:func:`design`), as a preset is loaded once.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve

from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.ilc_config import ILCConfig
from brhl_baselines.lifted import LiftedILC, LiftedModel
from brhl_baselines.lifted_cache import lifted_model
from brhl_gym.errors import expect


def norm_optimal_gain(t: np.ndarray, q_weight, r_weight) -> np.ndarray:
    """L = (Rw + T' Qw T)^-1 T' Qw for diagonal weights.

    Args:
        t: T (M x M), the lifted map from input to output.
        q_weight: the diagonal of Qw: a scalar, or one weight per output (M,) (1/rad^2 for angles).
        r_weight: the diagonal of Rw: a scalar or (M,) (1/(N m)^2 for torques); positive.

    Returns:
        L (M x M), the learning operator of the update f_{k+1} = f_k + L e_k.
    """
    t = np.asarray(t, dtype=float)
    m = t.shape[1]
    qw = np.broadcast_to(np.asarray(q_weight, dtype=float), (t.shape[0],))
    rw = np.broadcast_to(np.asarray(r_weight, dtype=float), (m,))
    expect(bool(np.all(qw >= 0)) and bool(np.any(qw > 0)), "q_weight", q_weight, "non-negative, not all zero")
    expect(bool(np.all(rw > 0)), "r_weight", r_weight, "positive")
    tq = t.T * qw  # T' Qw
    return solve(np.diag(rw) + tq @ t, tq, assume_a="pos")


@dataclass(frozen=True)
class NormOptimalConfig:
    """The weights and the feedback of :class:`NormOptimalILC`.

    Attributes:
        gamma: G, current-cycle P gain (N m/deg), as in :class:`brhl_baselines.ilc_config.ILCConfig`.
        gamma_d: Gd, current-cycle D gain (N m s/deg).
        q_weight: weight of each joint's squared angle error (hip, knee, ankle), 1/rad^2.
        r_weight: weight of the squared input change, 1/(N m)^2; larger is slower and more cautious.
        learning_gain: a factor beta in (0, 1] on L; below 1 it averages non-repetitive noise over trials.
        q_filter_hz: cutoff of the zero-phase Q-filter on the learned input (Hz), or None.
        q_filter_order: order of that filter.
        saturation: bound of the learned input as a fraction of the torque limits, or None.
    """

    gamma: float | tuple = 0.0
    gamma_d: float | tuple = 0.0
    q_weight: tuple[float, float, float] = (1.0, 1.0, 1.0)
    r_weight: float = 1e-7
    learning_gain: float = 1.0
    q_filter_hz: float | None = None
    q_filter_order: int = 2
    saturation: float | None = None

    from_dict = classmethod(ILCConfig.from_dict.__func__)
    """The configuration of a JSON dict (lists become tuples), as :meth:`ILCConfig.from_dict`."""

    def __post_init__(self) -> None:
        """Validate the weights (the feedback options are validated by :meth:`feedback`)."""
        qw = np.asarray(self.q_weight, dtype=float)
        expect(qw.shape == (3,) and bool(np.all(np.isfinite(qw) & (qw >= 0))) and bool(np.any(qw > 0)),
               "q_weight", self.q_weight, "three finite non-negative weights (hip, knee, ankle), not all zero")
        expect(isinstance(self.r_weight, int | float) and math.isfinite(self.r_weight) and self.r_weight > 0,
               "r_weight", self.r_weight, "a positive weight in 1/(N m)^2")
        expect(isinstance(self.learning_gain, int | float) and 0 < self.learning_gain <= 1, "learning_gain",
               self.learning_gain, "a factor in (0, 1]")
        self.feedback()

    def feedback(self) -> ILCConfig:
        """The current-cycle part as an :class:`~brhl_baselines.ilc_config.ILCConfig` (no P-type learning, parallel)."""
        return ILCConfig(gamma=self.gamma, gamma_d=self.gamma_d, q_filter_hz=self.q_filter_hz,
                         q_filter_order=self.q_filter_order, accumulate_feedback=False, saturation=self.saturation)


_DESIGNS: dict[tuple, tuple[LiftedILC, np.ndarray]] = {}
"""Designs of this process by (model digest, configuration), the most recent :data:`_DESIGNS_KEPT`."""
_DESIGNS_KEPT = 16


def design(config: NormOptimalConfig, model: LiftedModel) -> tuple[LiftedILC, np.ndarray]:
    """The lifted law of ``config``'s feedback on ``model`` and the learning gain L (3N, 3N), computed once.

    Keyed by a digest of the model's arrays and by ``config`` (frozen), so an equal model loaded again
    shares the design; both are read-only to the controllers that hold them.
    """
    digest = hashlib.sha256()
    for name in ("p", "pv", "u0", "y0", "v0", "r", "rv", "grid"):
        digest.update(np.ascontiguousarray(getattr(model, name)).tobytes())
    key = (digest.hexdigest(), model.control_dt, config)
    try:
        found = _DESIGNS.get(key)
    except TypeError:  # a configuration holding a list: not hashable, designed afresh
        key, found = None, None
    if found is None:
        lifted = LiftedILC(model, config.feedback())
        qw = np.tile(np.asarray(config.q_weight, dtype=float), model.n_steps)
        found = lifted, config.learning_gain * norm_optimal_gain(lifted.feedforward_map(), qw, config.r_weight)
        found[1].setflags(write=False)
        if key is not None:
            while len(_DESIGNS) >= _DESIGNS_KEPT:
                _DESIGNS.pop(next(iter(_DESIGNS)))
            _DESIGNS[key] = found
    return found


class NormOptimalILC(OpenClosedILC):
    """Norm-optimal ILC: the feedback of :class:`~brhl_baselines.ilc.OpenClosedILC`, a model-computed learning.

    Args:
        config: weights and feedback.
        model: the identified lifted model (:func:`brhl_baselines.lifted_cache.lifted_model`).
        torque_limits: the bionic leg's torque limits (N m).
        control_dt: control period (s).
    """

    def __init__(self, config: NormOptimalConfig, model: LiftedModel, torque_limits,
                 control_dt: float = 0.005) -> None:
        self.no_config = config
        feedback = config.feedback()
        super().__init__(feedback, torque_limits, control_dt, model.n_steps)
        self.lifted, self.learning = design(config, model)

    @classmethod
    def for_env(cls, env, config: NormOptimalConfig, model: LiftedModel | None = None) -> NormOptimalILC:
        """The controller for a ``BRHL/Track-v0`` environment, on its cached nominal model by default."""
        raw = env.unwrapped
        model = model if model is not None else lifted_model(env)
        expect(model.n_steps == raw.n_steps, "model", f"{model.n_steps} steps",
               f"a model of the env's {raw.n_steps}-step trial")
        return cls(config, model, raw.params.bionic.torque_limits, raw.control_dt)

    def end_trial(self, trial: dict) -> None:
        """f_{k+1} = Q (f_k + L e_k), e_k the trial's measured angle errors at t_1 .. t_N."""
        self._complete_errors(trial)
        step = self.learning @ self._e[1:].ravel()
        self._learn(self.feedforward + step.reshape(-1, 3))

    def predict_rms(self, iterations: int) -> np.ndarray:
        """The model's E_RMS (deg) of iterations 1..K."""
        return self.lifted.predict_rms(iterations, learning=self.learning)
