"""A magnetorheological (MR) damper for a prosthetic knee: coil lag, two force models, the semi-active limit.

Sign convention: ``x`` (m) is the piston displacement from mid-stroke, positive in extension, ``xdot``
(m/s) its velocity, and the force ``F`` (N) is the force the damper exerts *against* extension. The power
the damper absorbs is then ``F * xdot``; a damper that can only dissipate has ``F * xdot >= 0``. This is
Spencer's convention, in which a viscous damper is ``F = c xdot``. Moved from mid-stroke at a steady
+-v, each model's force opposes the velocity and is odd in v but for two offsets, which push the piston
one way whatever its motion: Bingham's f0 (0 by default) and Bouc-Wen's accumulator term k1 (x - x0),
negative for x < x0 (-71.5 N at mid-stroke with the defaults): the accumulator pushes the piston out. In
the knee (:mod:`brhl_gym.knee_actuator`) the piston extends as the knee extends, so the accumulator
pushes the knee towards extension.

The command is a coil current ``i_cmd`` (A), clipped to [0, i_max]. The field follows it with a first-order
lag, dI/dt = -eta (I - i_cmd), eta = 190 1/s (Spencer et al. 1997: a field lag of about 5 ms), integrated
exactly over each step with the command held, so the time constant 1/eta is exact for any step.

Two force models, chosen by name (:data:`MODELS`), each a frozen dataclass of parameters in SI units:

* ``"bingham"`` (:class:`BinghamParams`, Stanway et al. 1987): F = f_c(I) sgn(xdot) + c0 xdot + f0;
* ``"bouc_wen"`` (:class:`BoucWenParams`, Spencer, Dyke, Sain & Carlson 1997): a Bouc-Wen hysteretic
  state z in series with a dashpot c1 and springs k0, k1.

Semi-active limit: the model force can deliver power (the accumulator preload k1 (x - x0), an offset f0,
or Bouc-Wen hysteresis lagging a velocity reversal). A real MR damper cannot, so whenever the model
force would have ``F * xdot < 0`` the applied force is 0 (:func:`passive_force`); :class:`MRDamper` keeps
both. Control helpers: :func:`clipped_optimal` (Dyke et al. 1996) and :func:`bingham_current_for`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from brhl_gym.errors import expect

_CM = 0.01  # m per cm: Spencer et al. (1997) give their parameters in cm units
_BELOW_ONE = 1.0 - 2.0**-53  # the largest float below 1: keeps atanh finite for z on its bound


def _check_real(name: str, value: object, allowed: str) -> float:
    """``value`` as a float, or :class:`ArgumentError` unless it is a finite real number."""
    if type(value) is float and value - value == 0.0:  # the per-step path: a finite float, no ABC check
        return value
    expect(isinstance(value, numbers.Real) and math.isfinite(value), name, value, allowed)
    return float(value)


def _check_array(name: str, value: ArrayLike, allowed: str) -> np.ndarray:
    """``value`` as a float array, or :class:`ArgumentError` unless it is numeric and finite everywhere."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        a = None
    expect(a is not None and bool(np.all(np.isfinite(a))), name, value, allowed)
    return a


def _out(a: np.ndarray) -> float | np.ndarray:
    """A float for a 0-d result, the array otherwise."""
    return float(a) if a.ndim == 0 else a


@dataclass(frozen=True, kw_only=True)
class MRParams:
    """The coil, shared by both force models. Subclasses add a force model's parameters.

    Attributes:
        i_max: the largest coil current (A); commands are clipped to [0, i_max].
        eta: rate of the first-order field lag (1/s): 190 1/s, a 5.3 ms time constant (Spencer et al.
            1997).
    """

    name: ClassVar[str] = ""
    rules: ClassVar[tuple[tuple[str, str, str], ...]] = (("i_max", "positive", "A"), ("eta", "positive", "1/s"))
    """(field, sign, unit): each field must be finite and positive, non-negative or of either sign."""
    i_max: float = 2.0
    eta: float = 190.0

    def __post_init__(self) -> None:
        """Validate every field named in :attr:`rules`."""
        tests = {"positive": lambda v: v > 0, "non-negative": lambda v: v >= 0, "finite": lambda v: True}
        for field_name, sign, unit in self.rules:
            value = getattr(self, field_name)
            ok = isinstance(value, numbers.Real) and math.isfinite(value) and tests[sign](value)
            expect(ok, field_name, value, f"a finite{'' if sign == 'finite' else ', ' + sign} number in {unit}")


@dataclass(frozen=True, kw_only=True)
class BinghamParams(MRParams):
    """Bingham plastic model, F = (f_c0 + f_c1 I) sgn(xdot) + c0 xdot + f0 (Stanway et al. 1987).

    Stanway, Sproston & Stevens (1987), *J Electrostatics* 20(2):167-184; reviewed in Spencer et al.
    (1997). sgn(0) = 0. The defaults are sized for the knee of a 75 kg walker, which needs 0.9-1.7 kN
    (knee moments of 45-50 N m on a 30-50 mm lever): at i_max = 2 A the yield force is 20 + 750 * 2 = 1520 N, and with
    c0 = 300 N s/m the full-current force stays within 1.7 kN up to 0.6 m/s. Off, the damper resists with
    20 N + 300 N s/m, a few N m at the knee in swing.

    Attributes:
        f_c0: yield force at zero current (N).
        f_c1: yield force per ampere (N/A).
        c0: post-yield viscous damping (N s/m).
        f0: force offset, e.g. an accumulator (N); 0 by default.
    """

    name: ClassVar[str] = "bingham"
    rules: ClassVar[tuple[tuple[str, str, str], ...]] = MRParams.rules + (
        ("f_c0", "non-negative", "N"), ("f_c1", "non-negative", "N/A"), ("c0", "non-negative", "N s/m"),
        ("f0", "finite", "N"))
    f_c0: float = 20.0
    f_c1: float = 750.0
    c0: float = 300.0
    f0: float = 0.0


@dataclass(frozen=True, kw_only=True)
class BoucWenParams(MRParams):
    """Modified Bouc-Wen model of Spencer, Dyke, Sain & Carlson (1997), *J Eng Mech* 123(3):230-238.

    F = c1 ydot + k1 (x - x0), with the internal displacement y and the hysteretic state z (m):

        zdot = -gamma |xdot - ydot| z |z|^(n-1) - beta (xdot - ydot) |z|^n + A (xdot - ydot),
        ydot = [alpha z + c0 xdot + k0 (x - y)] / (c0 + c1),

    alpha = alpha_a + alpha_b u, c1 = c1a + c1b u, c0 = c0a + c0b u, u the voltage (V). Spencer lags u
    behind the command voltage; here the current is lagged and u = (v_max / i_max) I: the coil driver maps
    [0, i_max] onto Spencer's 0-2.25 V. The defaults are the values of
    Spencer et al. 1997 (about +-1.5 kN at 2.25 V), converted from cm to m:
    N s/cm and N/cm times 100 (c0a 21.0 N s/cm = 2100 N s/m, k0 46.9 N/cm = 4690 N/m, ...), x0 14.3 cm =
    0.143 m, and gamma, beta 363 cm^-2 = 363e4 m^-2 because z is a length (cm^-n to m^-n is 100^n, n = 2);
    A and n have no unit. |z| stays below (A / (gamma + beta))^(1/n) = 6.44 mm.

    z and y are stiff (z reaches its bound in well under a millisecond at 0.1 m/s): each step is split into
    classical Runge-Kutta sub-steps of ``substep_factor / lam``, lam (1/s) a bound on the fastest rate at
    the step's start; 0.5 is well inside RK4's stability limit of 2.8. With Spencer's shape (n = 2,
    beta = gamma), z is a closed-form function of w = x - y along each stretch where w moves one way
    (:func:`bouc_wen_z_along`): only w is integrated, whose fastest rate, (alpha A + k0) / (c0 + c1), is
    far below z's at speed, so a step needs a few sub-steps rather than tens. Other shapes integrate
    (y, z) (:func:`rk4_y_z`, lam from :func:`bouc_wen_rate_bound`).

    Attributes:
        c0a: viscous damping at large velocity, 0 V (N s/m).
        c0b: its increase per volt (N s/(m V)).
        k0: stiffness at large velocity (N/m).
        c1a: viscous damping at low velocity, 0 V (N s/m); positive.
        c1b: its increase per volt (N s/(m V)).
        k1: accumulator stiffness (N/m).
        x0: initial displacement of the accumulator spring k1 (m).
        alpha_a: evolutionary coefficient at 0 V (N/m).
        alpha_b: its increase per volt (N/(m V)).
        gamma: hysteresis shape parameter (m^-n); positive.
        beta: hysteresis shape parameter (m^-n); |beta| <= gamma keeps z bounded.
        a: hysteresis parameter A (dimensionless); positive.
        n: hysteresis exponent (dimensionless); at least 1.
        v_max: Spencer's voltage at i_max (V).
        substep_factor: internal step as a fraction of the fastest time constant (dimensionless), in (0, 1].
    """

    name: ClassVar[str] = "bouc_wen"
    rules: ClassVar[tuple[tuple[str, str, str], ...]] = MRParams.rules + (
        ("c0a", "non-negative", "N s/m"), ("c0b", "non-negative", "N s/(m V)"), ("k0", "non-negative", "N/m"),
        ("c1a", "positive", "N s/m"), ("c1b", "non-negative", "N s/(m V)"), ("k1", "non-negative", "N/m"),
        ("x0", "finite", "m"), ("alpha_a", "non-negative", "N/m"), ("alpha_b", "non-negative", "N/(m V)"),
        ("gamma", "positive", "m^-n"), ("beta", "finite", "m^-n"), ("a", "positive", "(dimensionless)"),
        ("n", "positive", "(dimensionless)"), ("v_max", "positive", "V"),
        ("substep_factor", "positive", "(dimensionless)"))
    c0a: float = 21.0 / _CM
    c0b: float = 3.50 / _CM
    k0: float = 46.9 / _CM
    c1a: float = 283.0 / _CM
    c1b: float = 2.95 / _CM
    k1: float = 5.00 / _CM
    x0: float = 14.3 * _CM
    alpha_a: float = 140.0 / _CM
    alpha_b: float = 695.0 / _CM
    gamma: float = 363.0 / _CM**2
    beta: float = 363.0 / _CM**2
    a: float = 301.0
    n: float = 2.0
    v_max: float = 2.25
    substep_factor: float = 0.5

    def __post_init__(self) -> None:
        """Validate the fields, and |beta| <= gamma, n >= 1 and substep_factor <= 1."""
        super().__post_init__()
        expect(abs(self.beta) <= self.gamma, "beta", self.beta, f"at most gamma = {self.gamma!r} in magnitude")
        expect(self.n >= 1.0, "n", self.n, "at least 1")
        expect(self.substep_factor <= 1.0, "substep_factor", self.substep_factor, "in (0, 1]")

    @property
    def z_bound(self) -> float:
        """The largest |z| (m): (A / (gamma + beta))^(1/n)."""
        return (self.a / (self.gamma + self.beta)) ** (1.0 / self.n)

    def voltage(self, current: float) -> float:
        """Spencer's voltage u (V) for a coil current (A): the driver maps [0, i_max] onto [0, v_max]."""
        return self.v_max / self.i_max * current


MODELS: dict[str, type[MRParams]] = {p.name: p for p in (BinghamParams, BoucWenParams)}
"""The force models by name, each with its parameter class."""


def coil_current(current: float, i_cmd: float, dt: float, eta: float) -> float:
    """The current (A) after ``dt`` (s) of dI/dt = -eta (I - i_cmd), the command held: exact.

    Args:
        current: the current at the start (A).
        i_cmd: the (already clipped) command (A).
        dt: the time step (s).
        eta: the lag's rate (1/s).
    """
    return i_cmd + (current - i_cmd) * math.exp(-eta * dt)


def bingham_force(params: BinghamParams, xdot: ArrayLike, current: ArrayLike) -> float | np.ndarray:
    """Bingham force (N) against extension, F = (f_c0 + f_c1 I) sgn(xdot) + c0 xdot + f0, sgn(0) = 0.

    Args:
        params: the model.
        xdot: piston velocity (m/s), positive in extension.
        current: effective coil current (A).
    """
    if type(xdot) is float and type(current) is float:  # the per-step path: plain arithmetic
        sign = 1.0 if xdot > 0 else -1.0 if xdot < 0 else 0.0
        return (params.f_c0 + params.f_c1 * current) * sign + params.c0 * xdot + params.f0
    v, i = np.asarray(xdot, dtype=float), np.asarray(current, dtype=float)
    return _out((params.f_c0 + params.f_c1 * i) * np.sign(v) + params.c0 * v + params.f0)


def bouc_wen_rates(p: BoucWenParams, x: float, xdot: float, y: float, z: float, u: float) -> tuple[float, float]:
    """Time derivatives (ydot, zdot) in m/s of the modified Bouc-Wen model (Spencer et al. 1997, eqs. 5-7).

    Plain arithmetic, so it accepts floats or numpy arrays.

    Args:
        p: the model.
        x: piston displacement (m).
        xdot: piston velocity (m/s).
        y: internal displacement (m).
        z: hysteretic state (m).
        u: voltage (V).
    """
    alpha, c0, c1 = p.alpha_a + p.alpha_b * u, p.c0a + p.c0b * u, p.c1a + p.c1b * u
    ydot = (alpha * z + c0 * xdot + p.k0 * (x - y)) / (c0 + c1)
    r = xdot - ydot
    az = abs(z)
    zdot = -p.gamma * abs(r) * z * az ** (p.n - 1.0) - p.beta * r * az**p.n + p.a * r
    return ydot, zdot


def bouc_wen_force(p: BoucWenParams, x: float, xdot: float, y: float, z: float, u: float) -> float:
    """Modified Bouc-Wen force (N) against extension, F = c1 ydot + k1 (x - x0), from the state.

    Args:
        p: the model.
        x: piston displacement (m).
        xdot: piston velocity (m/s).
        y: internal displacement (m).
        z: hysteretic state (m).
        u: voltage (V).
    """
    ydot, _ = bouc_wen_rates(p, x, xdot, y, z, u)
    return (p.c1a + p.c1b * u) * ydot + p.k1 * (x - p.x0)


def bouc_wen_rate_bound(p: BoucWenParams, x: float, xdot: float, y: float, z: float, u: float) -> float:
    """An upper estimate (1/s) of the fastest rate of the (y, z) dynamics: a Gershgorin bound on its Jacobian.

    With D = c0 + c1 >= c0a + c1a, r = xdot - ydot and Z = max(|z|, z_bound): |d zdot/dz| <= n (gamma +
    |beta|) Z^(n-1) |r|, |d zdot/dr| <= A + (gamma + |beta|) Z^n, |d r/dz| = alpha / D, |d r/dy| = k0 / D.

    Args:
        p: the model.
        x: piston displacement (m).
        xdot: piston velocity (m/s).
        y: internal displacement (m).
        z: hysteretic state (m).
        u: the largest voltage over the step (V).
    """
    d, alpha = p.c0a + p.c1a, p.alpha_a + p.alpha_b * u
    zz, g = max(abs(z), p.z_bound), p.gamma + abs(p.beta)
    r = ((p.c1a + p.c1b * u) * abs(xdot) + alpha * zz + p.k0 * abs(x - y)) / d
    coupling = (alpha + p.k0) / d
    return p.n * g * zz ** (p.n - 1.0) * r + (p.a + g * zz**p.n + 1.0) * coupling


def bouc_wen_z_along(w0: float, z0: float, direction: float, a: float, z_bound: float):
    """The hysteretic state z as a function of w = x - y while w moves one way from (w0, z0), n = 2, beta = gamma.

    With n = 2 and beta = gamma, eq. 7 of Spencer et al. (1997) divided by dw/dt is rate-independent. Let
    s = ``direction`` (+1 while w grows, -1 while it falls) and zeta = s z, the hysteretic state measured along
    the motion. Then dzeta/d(s w) = A against the motion (zeta < 0: the z^2 terms cancel), and
    A (1 - zeta^2 / z_bound^2) with it, z_bound^2 = A / (beta + gamma). So zeta rises linearly to 0, then
    as z_bound tanh. Returns the function w -> z (m); it continues both formulas smoothly a little behind w0.

    Args:
        w0: w at the start (m).
        z0: z at the start (m), |z0| <= z_bound.
        direction: s, the sign of dw/dt (+1 or -1).
        a: Bouc-Wen's A (dimensionless).
        z_bound: the largest |z| (m), :attr:`BoucWenParams.z_bound`.
    """
    zeta0, k = direction * z0, a / z_bound
    if zeta0 >= 0.0:
        offset = math.atanh(min(zeta0 / z_bound, _BELOW_ONE))
        return lambda w: direction * z_bound * math.tanh(offset + k * direction * (w - w0))
    to_zero = -zeta0 / a  # how far w moves before z crosses 0

    def z_of(w: float) -> float:
        d = direction * (w - w0)
        return direction * (zeta0 + a * d if d <= to_zero else z_bound * math.tanh(k * (d - to_zero)))

    return z_of


def passive_force(model_force: ArrayLike, xdot: ArrayLike) -> float | np.ndarray:
    """The force (N) a semi-active damper can apply: ``model_force``, or 0 where it would deliver power.

    The damper only dissipates: where ``model_force * xdot < 0`` (N m/s) the applied force is 0. At
    xdot = 0 the force does no work and is kept (a locked damper can hold a load).

    Args:
        model_force: the force model's output (N) against extension.
        xdot: piston velocity (m/s).
    """
    if type(model_force) is float and type(xdot) is float:  # the per-step path: plain arithmetic
        return 0.0 if model_force * xdot < 0.0 else model_force
    f, v = np.asarray(model_force, dtype=float), np.asarray(xdot, dtype=float)
    return _out(np.where(f * v < 0.0, 0.0, f))


def clipped_optimal(desired_force: ArrayLike, damper_force: ArrayLike, i_max: float) -> float | np.ndarray:
    """Clipped-optimal command (A): i_max where H((f_desired - f) f) = 1, else 0 (Dyke et al. 1996).

    Dyke, Spencer, Sain & Carlson (1996), *Smart Mater Struct* 5(5):565-575: the command is the maximum
    when the desired and the measured damper forces have the same sign and the desired one is larger in
    magnitude, zero otherwise (including when either is 0 or they are equal).

    Args:
        desired_force: the force (N) a controller wants, against extension.
        damper_force: the damper's measured force (N), against extension.
        i_max: the largest coil current (A).
    """
    i_max = _check_real("i_max", i_max, "a finite, non-negative current in A")
    expect(i_max >= 0.0, "i_max", i_max, "a finite, non-negative current in A")
    fd = _check_array("desired_force", desired_force, "finite forces in N")
    fm = _check_array("damper_force", damper_force, "finite forces in N")
    return _out(np.where((fd - fm) * fm > 0.0, i_max, 0.0))


def bingham_current_for(params: BinghamParams, desired_force: ArrayLike, xdot: ArrayLike) -> float | np.ndarray:
    """The current (A) in [0, i_max] whose Bingham force at ``xdot`` is closest to ``desired_force``.

    The Bingham force is affine in I with slope f_c1 sgn(xdot), so the answer is the exact solution
    I = ((f_desired - c0 xdot - f0) sgn(xdot) - f_c0) / f_c1 clipped to [0, i_max]. It is 0 wherever the
    desired force would need power (``desired_force * xdot <= 0``, which includes xdot = 0) or f_c1 = 0.

    Args:
        params: the model.
        desired_force: the force (N) wanted, against extension.
        xdot: piston velocity (m/s).
    """
    if type(desired_force) is float and type(xdot) is float and math.isfinite(desired_force + xdot):
        if not desired_force * xdot > 0.0 or params.f_c1 <= 0:  # the per-step path: plain arithmetic
            return 0.0
        sign = 1.0 if xdot > 0 else -1.0
        needed = ((desired_force - params.c0 * xdot - params.f0) * sign - params.f_c0) / params.f_c1
        return min(max(needed, 0.0), params.i_max)
    fd = _check_array("desired_force", desired_force, "finite forces in N")
    v = _check_array("xdot", xdot, "finite velocities in m/s")
    s = np.sign(v)
    yield_needed = (fd - params.c0 * v - params.f0) * s - params.f_c0
    slope = params.f_c1 if params.f_c1 > 0 else math.inf
    current = np.clip(yield_needed / slope, 0.0, params.i_max)
    return _out(np.where(fd * v > 0.0, current, 0.0))


def rk4_y_z(p: BoucWenParams, duration: float, x_start: float, xdot: float, y: float, z: float, current: float,
            i_cmd: float) -> tuple[float, float, int]:
    """(y, z) in m after ``duration`` s of Spencer's eqs. 5-7 by classical RK4 (any shape), and the sub-steps taken.

    The piston starts at ``x_start`` (m) and moves at ``xdot`` (m/s); the coil current starts at ``current``
    (A) and follows the held command ``i_cmd`` exactly. The sub-steps are ``substep_factor`` over the
    Jacobian bound :func:`bouc_wen_rate_bound` at the start.
    """
    volts = p.v_max / p.i_max
    lam = bouc_wen_rate_bound(p, x_start, xdot, y, z, volts * max(current, i_cmd))
    n_sub = max(1, math.ceil(duration * lam / p.substep_factor))
    h = duration / n_sub
    half_h, half_decay, decay = 0.5 * h, math.exp(-0.5 * p.eta * h), math.exp(-p.eta * h)
    e = current - i_cmd  # the current's distance to the command (A)
    u_a = volts * current
    for k in range(n_sub):
        xa = x_start + xdot * (k * h)
        u_m, u_b = volts * (i_cmd + e * half_decay), volts * (i_cmd + e * decay)
        y1, z1 = bouc_wen_rates(p, xa, xdot, y, z, u_a)
        y2, z2 = bouc_wen_rates(p, xa + half_h * xdot, xdot, y + half_h * y1, z + half_h * z1, u_m)
        y3, z3 = bouc_wen_rates(p, xa + half_h * xdot, xdot, y + half_h * y2, z + half_h * z2, u_m)
        y4, z4 = bouc_wen_rates(p, xa + h * xdot, xdot, y + h * y3, z + h * z3, u_b)
        y += h / 6.0 * (y1 + 2.0 * y2 + 2.0 * y3 + y4)
        z += h / 6.0 * (z1 + 2.0 * z2 + 2.0 * z3 + z4)
        e *= decay
        u_a = u_b
    return y, z, n_sub


class MRDamper:
    """A semi-active MR damper: coil lag, a force model, and the passivity limit, stepped in time.

    Each :meth:`step` advances the coil current (exactly) and, for Bouc-Wen, the internal states y and z
    over ``dt``, and returns the force at its end. After :meth:`reset`, the current, forces and energy are 0,
    z = 0 and y equals the reset displacement (the internal spring k0 relaxed).

    Args:
        model: a name from :data:`MODELS` (its default parameters) or a parameter object.

    Attributes:
        params: the force model's parameters.
        current: effective coil current (A).
        model_force: the force model's output (N) against extension, before the passivity limit.
        force: the applied force (N) against extension: ``model_force``, or 0 where that would deliver
            power (``model_force * xdot < 0``).
        substeps: the RK4 sub-steps taken since the reset (Bouc-Wen; 0 for Bingham).
        dissipated_energy: sum of ``force * xdot * dt`` over the steps since the reset (J), the force at each
            step's end times the step's velocity; non-negative and non-decreasing.
    """

    def __init__(self, model: str | MRParams = "bingham") -> None:
        if isinstance(model, str):
            names = ", ".join(repr(k) for k in MODELS)
            expect(model in MODELS, "model", model, f"one of {names} or a parameter object")
            model = MODELS[model]()
        expect(isinstance(model, MRParams), "model", model, "a model name or a BinghamParams/BoucWenParams")
        self.params: MRParams = model
        self.reset()

    def reset(self, *, x: float = 0.0) -> None:
        """Zero the current, forces, energy and z; set y = ``x`` (m), the piston displacement now."""
        self.current = 0.0
        self.model_force = 0.0
        self.force = 0.0
        self.dissipated_energy = 0.0
        self.substeps = 0
        self._y = _check_real("x", x, "a finite piston displacement in m")
        self._z = 0.0

    @property
    def y(self) -> float:
        """Bouc-Wen internal displacement (m); unused by Bingham."""
        return self._y

    @property
    def z(self) -> float:
        """Bouc-Wen hysteretic state (m); 0 for Bingham."""
        return self._z

    def step(self, dt: float, x: float, xdot: float, i_cmd: float) -> float:
        """Advance by ``dt`` and return the applied force (N) against extension at its end.

        The piston is taken to move at the constant velocity ``xdot`` over the step, reaching ``x`` at its
        end; the command is held over the step.

        Args:
            dt: time step (s), positive.
            x: piston displacement from mid-stroke at the end of the step (m), positive in extension.
            xdot: piston velocity over the step (m/s), positive in extension.
            i_cmd: commanded coil current (A); clipped to [0, i_max].
        """
        dt = _check_real("dt", dt, "a finite, positive time step in s")
        expect(dt > 0.0, "dt", dt, "a finite, positive time step in s")
        x = _check_real("x", x, "a finite piston displacement in m")
        xdot = _check_real("xdot", xdot, "a finite piston velocity in m/s")
        i_cmd = _check_real("i_cmd", i_cmd, "a finite coil current in A")
        p = self.params
        i_cmd = min(max(i_cmd, 0.0), p.i_max)
        if isinstance(p, BoucWenParams):
            self._advance_bouc_wen(p, dt, x, xdot, i_cmd)
            self.current = coil_current(self.current, i_cmd, dt, p.eta)
            self.model_force = bouc_wen_force(p, x, xdot, self._y, self._z, p.voltage(self.current))
        else:
            self.current = coil_current(self.current, i_cmd, dt, p.eta)
            self.model_force = bingham_force(p, xdot, self.current)
        self.force = passive_force(self.model_force, xdot)
        self.dissipated_energy += self.force * xdot * dt
        return self.force

    def _advance_bouc_wen(self, p: BoucWenParams, dt: float, x: float, xdot: float, i_cmd: float) -> None:
        """Integrate y and z over the step by RK4 sub-steps, with the current's exact exponential path.

        Spencer's shape (n = 2, beta = gamma) has z in closed form along w = x - y (:func:`bouc_wen_z_along`),
        which leaves the one slow state w to integrate (:meth:`_advance_along_w`); other shapes integrate
        (y, z) together.
        """
        if p.n == 2.0 and p.beta == p.gamma:
            self._advance_along_w(p, dt, x, xdot, i_cmd)
            return
        self._y, self._z, n_sub = rk4_y_z(p, dt, x - xdot * dt, xdot, self._y, self._z, self.current, i_cmd)
        self.substeps += n_sub

    def _advance_along_w(self, p: BoucWenParams, dt: float, x: float, xdot: float, i_cmd: float) -> None:
        """RK4 sub-steps on w = x - y alone, z following w in closed form (n = 2, beta = gamma).

        dw/dt = xdot - ydot = xdot - [alpha z(w) + c0 xdot + k0 w] / (c0 + c1) (Spencer et al. 1997, eq. 6),
        with z(w) from the sub-step's start along the direction of dw/dt there (:func:`bouc_wen_z_along`). Its
        fastest rate is (alpha A + k0) / (c0 + c1), since dz/dw <= A; the sub-steps are ``substep_factor`` over
        that rate at the step's largest voltage.
        """
        x_start = x - xdot * dt
        volts, k0, a, z_bound = p.v_max / p.i_max, p.k0, p.a, p.z_bound
        alpha_a, alpha_b, c0a, c0b, c1a, c1b = p.alpha_a, p.alpha_b, p.c0a, p.c0b, p.c1a, p.c1b
        lam = ((alpha_a + alpha_b * volts * max(self.current, i_cmd)) * a + k0) / (c0a + c1a)
        n_sub = max(1, math.ceil(dt * lam / p.substep_factor))
        self.substeps += n_sub
        h = dt / n_sub
        half_h, sixth_h = 0.5 * h, h / 6.0
        half_decay, decay = math.exp(-0.5 * p.eta * h), math.exp(-p.eta * h)
        z, e = self._z, self.current - i_cmd  # e: the current's distance to the command (A)
        w = x_start - self._y
        u = volts * (i_cmd + e)
        c0 = c0a + c0b * u
        alpha_s, c0x_s, inv_s = alpha_a + alpha_b * u, c0 * xdot, 1.0 / (c0 + c1a + c1b * u)
        for k in range(n_sub):
            u = volts * (i_cmd + e * half_decay)  # the sub-step's middle
            c0 = c0a + c0b * u
            alpha_m, c0x_m, inv_m = alpha_a + alpha_b * u, c0 * xdot, 1.0 / (c0 + c1a + c1b * u)
            u = volts * (i_cmd + e * decay)  # its end
            c0 = c0a + c0b * u
            alpha_e, c0x_e, inv_e = alpha_a + alpha_b * u, c0 * xdot, 1.0 / (c0 + c1a + c1b * u)
            r1 = xdot - (alpha_s * z + c0x_s + k0 * w) * inv_s
            forward = r1 >= 0.0
            z_at = bouc_wen_z_along(w, z, 1.0 if forward else -1.0, a, z_bound)  # z's branch from here on
            w2 = w + half_h * r1
            r2 = xdot - (alpha_m * z_at(w2) + c0x_m + k0 * w2) * inv_m
            w3 = w + half_h * r2
            r3 = xdot - (alpha_m * z_at(w3) + c0x_m + k0 * w3) * inv_m
            w4 = w + h * r3
            r4 = xdot - (alpha_e * z_at(w4) + c0x_e + k0 * w4) * inv_e
            if (r2 >= 0.0) is forward and (r3 >= 0.0) is forward and (r4 >= 0.0) is forward:
                w += sixth_h * (r1 + 2.0 * r2 + 2.0 * r3 + r4)
                z = z_at(w)
            else:  # w turns within the sub-step, where z leaves its branch: the (y, z) equations, near-still there
                xa = x_start + xdot * (k * h)
                y, z, n_turn = rk4_y_z(p, h, xa, xdot, xa - w, z, i_cmd + e, i_cmd)
                self.substeps += n_turn - 1
                w = xa + xdot * h - y
            e *= decay
            alpha_s, c0x_s, inv_s = alpha_e, c0x_e, inv_e
        self._y, self._z = x - w, z
