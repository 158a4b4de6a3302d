"""Automatic gain design for the paper's open-closed-loop law (Eq. 2) on the identified lifted model.

The paper leaves open how to choose Gamma and Gamma'. Here they come from the model: a Nelder-Mead
search in log space over what the lifted model predicts (:class:`brhl_baselines.lifted.LiftedILC`).

The objective is the mean of log E_k over the first K = 10 predicted trials, the log of the curve's
geometric mean. For a fixed first trial this is the predicted mean contraction per trial, weighted
towards the early trials; unlike E_K alone, it does not reward a curve that wanders before it ends low.
Two constraints apply:

- the inner feedback loop is stable on the model (:meth:`~brhl_baselines.lifted.LiftedILC.inner_loop_stable`).
  An unstable candidate is penalized by how much it amplifies, log(||P H^-1|| / ||P||), so that the
  search can find its way back;
- the trial-to-trial map converges (spectral radius < 1).

There are eight continuous factors:

- G = diag(kp) and Gd = diag(kd), per joint;
- G' = a G and G'd = td' G'.

Each search starts from one common bandwidth: kp proportional to each joint's inertia, read from the
model as the inverse of its response to a torque two steps earlier, and kd = 0.03 s x kp. Several
hip gains serve as starts, because the search is local. It runs for every given combination of lead
and Q-filter, in the parallel architecture.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import asdict, dataclass

import numpy as np
from scipy.optimize import minimize

from brhl_baselines.ilc_config import ILCConfig
from brhl_baselines.lifted import LiftedILC, LiftedModel

STARTS_KP_HIP = (3.0, 10.0)
"""Hip gains (N m/deg) of the search's starting points."""
START = {"kd_over_kp": 0.03, "a": 0.5, "tdp": 0.03}
"""The rest of each starting point: Kd = 0.03 s x Kp, G' = 0.5 G, G'd = 0.03 s x G'."""
BOUNDS = (1e-3, 1e3)
"""Every factor stays within these (in its unit)."""


def joint_shape(model: LiftedModel) -> np.ndarray:
    """W (3,): 1 / (each joint's angle one step after a unit torque on it), normalized to the hip."""
    w = 1.0 / np.abs(np.diag(model.p[3:6, 0:3]))
    return w / w[0]


def _rounded(x) -> tuple[float, ...]:
    """Four significant digits: readable JSON (the prediction is made with the rounded values)."""
    return tuple(float(f"{v:.4g}") for v in np.asarray(x, dtype=float))


def config_of(x: np.ndarray, lead: int, q_filter_hz: float | None) -> ILCConfig:
    """The law's configuration of log-factors ``x`` (kp x 3, kd x 3, a, td') and the discrete options."""
    v = np.exp(np.clip(x, *np.log(BOUNDS)))
    kp, kd, a, tdp = v[:3], v[3:6], v[6], v[7]
    return ILCConfig(gamma=_rounded(kp), gamma_d=_rounded(kd), gamma_prime=_rounded(a * kp),
                     gamma_prime_d=_rounded(tdp * a * kp), lead=lead, q_filter_hz=q_filter_hz,
                     accumulate_feedback=False)


@dataclass(frozen=True)
class Design:
    """One designed configuration and what the model predicts for it.

    Attributes:
        config: the law's gains and options.
        predicted_rms_deg: the predicted E_RMS of iterations 1..K (deg).
        contraction: (E_K / E_1)^(1 / (K - 1)), the predicted mean contraction per trial.
        spectral_radius: of the trial-to-trial map of the learned input.
        start_kp_hip: the search's starting hip gain (N m/deg).
        evaluations: model evaluations of the search.
    """

    config: ILCConfig
    predicted_rms_deg: tuple[float, ...]
    contraction: float
    spectral_radius: float
    start_kp_hip: float
    evaluations: int

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        out = asdict(self)
        out["config"] = asdict(self.config)
        return out


def start_point(model: LiftedModel, kp_hip: float) -> np.ndarray:
    """The log-factors of a search's start: kp at one common bandwidth from ``kp_hip``, then :data:`START`."""
    kp = kp_hip * joint_shape(model)
    return np.log(np.concatenate([kp, START["kd_over_kp"] * kp, [START["a"], START["tdp"]]]))


def design_one(model: LiftedModel, lead: int, q_filter_hz: float | None, start_kp_hip: float,
               iterations: int = 10, max_evaluations: int = 400) -> Design | None:
    """One search from one start; None when it ends on an unstable loop or a diverging map."""
    evaluated = [0]

    def cost(x) -> float:
        evaluated[0] += 1
        lifted = LiftedILC(model, config_of(x, lead, q_filter_hz))
        amplification = lifted.amplification()
        if amplification > 1.0:
            return 20.0 + math.log(amplification)
        rho = lifted.spectral_radius()
        if rho >= 1.0:
            return 10.0 + rho
        curve = lifted.predict_rms(iterations)
        return float(np.mean(np.log(curve))) if np.all(np.isfinite(curve)) and curve.min() > 0 else 10.0

    x0 = start_point(model, start_kp_hip)
    result = minimize(cost, x0, method="Nelder-Mead",
                      options={"maxfev": max_evaluations, "xatol": 1e-3, "fatol": 1e-4})
    config = config_of(result.x, lead, q_filter_hz)
    lifted = LiftedILC(model, config)
    rho = lifted.spectral_radius()
    if not lifted.inner_loop_stable() or rho >= 1.0:
        return None
    curve = lifted.predict_rms(iterations)
    return Design(config=config, predicted_rms_deg=tuple(map(float, curve)),
                  contraction=float((curve[-1] / curve[0]) ** (1.0 / max(iterations - 1, 1))),
                  spectral_radius=rho, start_kp_hip=float(start_kp_hip), evaluations=evaluated[0])


def design_open_closed(model: LiftedModel, iterations: int = 10, leads=(3,), q_filters=(20.0, 30.0),
                       starts=STARTS_KP_HIP, max_evaluations: int = 400) -> list[Design]:
    """Every search (lead x Q-filter x start), the valid designs best first (lowest mean log E_k)."""
    designs = [design_one(model, lead, q, start, iterations, max_evaluations)
               for lead, q, start in itertools.product(leads, q_filters, starts)]
    return sorted((d for d in designs if d is not None), key=lambda d: float(np.mean(np.log(d.predicted_rms_deg))))
