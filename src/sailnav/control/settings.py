"""NMPC settings: validated data (a scenario file's ``[controller]`` table).

Every field has a documented default; unknown keys, negative weights, a horizon below 1,
an unknown solver or input bounds that exclude every input are rejected at construction
with a :class:`~sailnav.errors.ConfigError` naming the key and the allowed range.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from sailnav.errors import ConfigError, validate_mapping

__all__ = ["SOLVERS", "ConstraintSettings", "NMPCSettings", "Weights", "parse_nmpc_settings"]

SOLVERS = ("sqpmethod", "fatrop", "ipopt", "rti")
"""``sqpmethod`` (qrqp QPs, Gauss-Newton Hessian), ``fatrop`` (structure-exploiting interior
point), ``ipopt`` (MUMPS), ``rti`` (one Gauss-Newton SQP iteration per step)."""

NonNeg = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Pos = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Weights(_Strict):
    """Diagonal tracking and input weights (the paper's Q and R).

    Position errors in m, heading error in rad, speed error in m/s; inputs in rad.
    The sheet is not penalised towards 0 (that drives the sail fully in); its rate is.
    """

    x: NonNeg = 1.0
    y: NonNeg = 1.0
    psi: NonNeg = 20.0
    speed: NonNeg = 1.0
    delta_r: NonNeg = 1.0
    delta_s_bar: NonNeg = 0.0
    rate_delta_r: NonNeg = 5.0
    rate_delta_s_bar: NonNeg = 5.0
    terminal: NonNeg = 5.0


class ConstraintSettings(_Strict):
    """The controllability constraints of the paper's eq 20.

    Parameters
    ----------
    sway, yaw_rate, roll, surge
        Switch each family on or off.
    eps_v, eps_r
        Margins of ``|v| >= eps_v`` (m/s) and ``|r| >= eps_r`` (rad/s).
    form
        How ``|v| >= eps_v`` (and ``|r|``) is posed: ``"sign_locked"`` (``s v >= eps`` with
        ``s`` the sign of the measured value, fixed over the horizon: convex in v),
        ``"squared"`` (``v^2 >= eps^2``, the smooth version of the paper's non-convex form)
        or ``"abs"`` (the paper's ``|v| >= eps`` literally; non-smooth at 0).
    soft
        Slack variables (L1 + small L2 penalty) that keep every solve feasible; the largest
        slack is reported. ``False`` imposes hard constraints.
    slack_l1, slack_l2
        Slack penalty weights.
    """

    sway: bool = True
    yaw_rate: bool = True
    roll: bool = True
    surge: bool = True
    eps_v: NonNeg = 0.01
    eps_r: NonNeg = 0.002
    form: Literal["sign_locked", "squared", "abs"] = "sign_locked"
    soft: bool = True
    slack_l1: NonNeg = 100.0
    slack_l2: NonNeg = 10.0


class NMPCSettings(_Strict):
    """Everything that defines one NMPC (data, not code).

    Parameters
    ----------
    dt
        Sampling time (s); the paper uses 0.2 s.
    horizon
        Number of shooting intervals N (the paper: 10).
    rk4_steps
        RK4 sub-steps per interval in the prediction model.
    solver
        One of :data:`SOLVERS`.
    max_iter
        Iteration cap per solve (real-time use).
    tol
        Solver tolerance.
    hessian
        ``"exact"`` Lagrangian Hessian (convexified by eigenvalue clipping in sqpmethod) or
        ``"gauss-newton"`` (the cost's constant Hessian; cheap but it ignores the curvature
        of the dynamics, which the sail's thrust maximum makes essential: it cycles on the
        tracking problems here, see docs/nmpc.md).
    jit
        Compile the prediction model (RK4 step and constraints) to C with the system compiler,
        cached on disk by a hash of the problem; falls back to the interpreter when no
        compiler is found.
    delta_r_max, delta_s_bar_min, delta_s_bar_max
        Input bounds (rad): ``|delta_r| <= delta_r_max``, sheet in ``[min, max]``.
    terminal_radius
        Terminal set X_f: the final predicted position within this distance (m, per axis)
        of the reference's final position (soft).
    wind
        Wind over the horizon: ``"hold"`` (the measured value) or ``"forecast"`` (the wind
        model's expectation, when the closed loop provides one).
    constraints
        The controllability constraints; ``None`` gives the baseline NMPC (paper's eq 2).
    """

    dt: Pos = 0.2
    horizon: Annotated[int, Field(ge=1, le=200)] = 10
    rk4_steps: Annotated[int, Field(ge=1, le=20)] = 1
    solver: Literal["sqpmethod", "fatrop", "ipopt", "rti"] = "sqpmethod"
    max_iter: Annotated[int, Field(ge=1, le=1000)] = 25
    tol: Pos = 1e-6
    hessian: Literal["exact", "gauss-newton"] = "exact"
    jit: bool = False
    weights: Weights = Weights()
    delta_r_max: Annotated[float, Field(gt=0, le=1.5708)] = 1.0471975511965976
    delta_s_bar_min: Annotated[float, Field(ge=0, le=1.5708)] = 0.0
    delta_s_bar_max: Annotated[float, Field(gt=0, le=1.5708)] = 1.5707963267948966
    terminal_radius: Pos = 5.0
    wind: Literal["hold", "forecast"] = "hold"
    constraints: ConstraintSettings | None = None

    @model_validator(mode="after")
    def _bounds(self) -> NMPCSettings:
        if self.delta_s_bar_min >= self.delta_s_bar_max:
            raise ValueError(f"delta_s_bar_min ({self.delta_s_bar_min}) must be below "
                             f"delta_s_bar_max ({self.delta_s_bar_max}): the bounds exclude "
                             "every sheet input")
        return self

    @property
    def aware(self) -> bool:
        """Whether any controllability constraint is on."""
        c = self.constraints
        return c is not None and (c.sway or c.yaw_rate or c.roll or c.surge)


def parse_nmpc_settings(data: dict | NMPCSettings | None, source: str = "<settings>"
                        ) -> NMPCSettings:
    """Validate a mapping (e.g. a TOML table) into :class:`NMPCSettings`."""
    if data is None:
        return NMPCSettings()
    if isinstance(data, NMPCSettings):
        return data
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: NMPC settings must be a table, got {type(data).__name__}",
                          source=source)
    return validate_mapping(NMPCSettings, data, source)
