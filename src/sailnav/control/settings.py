"""NMPC settings: validated data (a scenario file's ``[controller]`` table).

Every field has a documented default (the reasons are in ``docs/nmpc.md``); unknown keys,
negative weights, a horizon below 1, an unknown solver or input bounds that exclude every
input are rejected at construction with a :class:`~sailnav.errors.ConfigError` naming the
key and the allowed range.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, ValidationInfo, field_validator

from sailnav.errors import ConfigError, validate_mapping
from sailnav.schema import Strict, bounded

__all__ = ["MAX_ITER", "MAX_ITER_COLD", "QPSOLS", "SOLVERS", "ConstraintSettings",
           "NMPCSettings", "TackSettings", "Weights", "parse_nmpc_settings", "parse_table"]

SOLVERS = ("sqpmethod", "fatrop", "ipopt", "rti")
"""``sqpmethod`` (SQP, exact Hessian convexified by eigenvalue clipping, QPs by ``qpsol``),
``fatrop`` (structure-exploiting interior point), ``ipopt`` (interior point, MUMPS), ``rti``
(real-time iteration: one full SQP step per sampling time)."""
QPSOLS = ("piqp", "qrqp", "hpipm", "osqp")
"""QP solvers of ``sqpmethod`` and ``rti``: ``piqp`` (proximal interior point, sparse),
``qrqp`` (active set, sparse QR: fastest when the active set settles, a rare hard QP takes
100+ ms), ``hpipm`` (Riccati interior point on the detected stage structure), ``osqp``
(ADMM; slow to high accuracy)."""

MAX_ITER = {"sqpmethod": 2, "rti": 10, "ipopt": 50, "fatrop": 50}
"""Default iteration caps of a warm-started solve. ``sqpmethod``: 2. Its convexified Hessian
converges linearly (a factor ~0.7 per iteration from the shifted warm start, 4-40 iterations
to ``tol_du``), but the first input hardly moves after the second iteration and the next
step's warm start carries the iteration on: on the robustness matrix's cells 3 iterations
gave the same arrivals, closest approaches and zone times as 10 at 40-60 % of the solve
time, and 2 the same as 3 at 75 % of it; 1 degraded a mission and added fallbacks
(``docs/tuning.md``). The interior-point solvers take many cheap ones."""
MAX_ITER_COLD = {"sqpmethod": 30, "rti": 30, "ipopt": 150, "fatrop": 150}
"""Default iteration caps of a solve from a cold start (the first step, the retry)."""

Weight = bounded(0.0, 1e6)
"""A cost weight: 0 to 1e6 (beyond that the NLP's scaling breaks down)."""
Tol = bounded(0.0, 1.0, lo_open=True)


def _upto(hi: float, gt: bool = False) -> object:
    return bounded(0.0, hi, lo_open=gt)
Family = Literal["sway", "yaw_rate", "roll", "surge"]




class Weights(Strict):
    """Diagonal tracking and input weights (the paper's Q and R).

    Position errors in m, heading error in rad, speed error in m/s; inputs in rad. The sheet
    is not penalised towards 0 by default (that drives the sail fully in); its rate is.
    ``terminal`` multiplies the tracking weights at the last node.
    """

    x: Weight = 1.0
    y: Weight = 1.0
    psi: Weight = 20.0
    speed: Weight = 1.0
    delta_r: Weight = 1.0
    delta_s_bar: Weight = 0.0
    rate_delta_r: Weight = 5.0
    rate_delta_s_bar: Weight = 5.0
    terminal: Weight = 5.0


class TackSettings(Strict):
    """The aware controller's own tack decision (:mod:`sailnav.control.tacking`).

    Parameters
    ----------
    mode
        ``"beat"``: when the reference's heading points into the wind, beat towards its
        goal (the controller decides its tacks); ``"reference"``: follow the reference's
        tacks only (the paper's controller, which refuses a tack the reference did not
        plan).
    beat_angle_deg
        Close-hauled true wind angle of the beat (deg): the model's best upwind VMG angle,
        55 deg at 2.5-6 m/s (``sailnav polar``).
    enter_deg, exit_deg, dwell
        The reference points into the wind when its present heading (outside planned
        switches) has been within ``enter_deg`` of the measured wind's direction for
        ``dwell`` seconds; it is sailable again at ``exit_deg`` or more. Defaults: the
        model's polar speed is 0 below 40 deg and 1.23 m/s at 45 deg (2.65 m/s at 55), so
        no plan heads closer than 45 deg; 42.5 deg leaves room for the measured wind's
        noise, and the dwell for its gusts.
    max_turn_rate_deg, rate_window
        No beat starts while the measured wind turns faster than ``max_turn_rate_deg``
        (deg/s; a line fitted to its direction over the last ``rate_window`` seconds): the
        no-go zone (90 deg wide) then sweeps past the goal in under 30 s, sooner than a beat
        of two tacks (each about 10 s at 4 m/s) gains it back.
    lookahead
        Seconds ahead on the reference of the point a ``"lookahead"`` beat heads for.
    target
        What the beat heads for: ``"goal"``, the goal the reference leads to
        (``ReferenceWindow.goal``, its last point when it has none); ``"lookahead"``, the
        reference's point ``lookahead`` seconds ahead.
    band
        Half-width (m) of the corridor about the wind axis through the target: the boat
        tacks when it is farther than this to the side it is sailing towards.
    layline_margin_deg
        The boat tacks for the target when it lies this far (deg) beyond the other tack's
        close-hauled course (the lay line plus an allowance for leeway and the tack's loss).
    min_interval
        Shortest time (s) between two decisions (no dithering).
    turn_time
        Duration (s) of the tack's heading turn in the shaped reference; the
        controllability rows are suspended over it (with ``tack_pad``).
    """

    mode: Literal["beat", "reference"] = "beat"
    beat_angle_deg: Annotated[float, Field(gt=20.0, lt=90.0)] = 55.0
    enter_deg: Annotated[float, Field(ge=0.0, lt=90.0)] = 42.5
    exit_deg: Annotated[float, Field(ge=0.0, le=180.0)] = 55.0
    dwell: _upto(60.0) = 2.0
    max_turn_rate_deg: _upto(180.0) = 3.0
    rate_window: _upto(120.0, gt=True) = 10.0
    lookahead: _upto(120.0, gt=True) = 10.0
    target: Literal["goal", "lookahead"] = "goal"
    band: _upto(1000.0, gt=True) = 60.0
    layline_margin_deg: _upto(30.0) = 5.0
    min_interval: _upto(600.0) = 8.0
    turn_time: _upto(30.0, gt=True) = 7.0


class ConstraintSettings(Strict):
    """The controllability constraints of the paper's eq 20.

    Parameters
    ----------
    sway, yaw_rate, roll, surge
        Switch each family on or off.
    eps_v, eps_r
        Margins of ``|v| >= eps_v`` (m/s) and ``|r| >= eps_r`` (rad/s).
    form
        How ``|v| >= eps_v`` (and ``|r|``) is posed: ``"sign_locked"`` (``s_k v_k >= eps``
        with a sign ``s_k`` per stage chosen outside the solver, see ``sign_rule``: convex in
        v), ``"squared"`` (``v^2 >= eps^2``, the smooth version of the paper's non-convex
        form) or ``"abs"`` (the paper's ``|v| >= eps`` literally; non-smooth at 0).
    sign_rule
        How ``"sign_locked"`` picks the signs. ``"receding"``: a sign schedule over the
        stages that recedes with the horizon (each step shifts it one stage and the newest
        stage gets the sign the reference asks for: the turn towards the reference point at
        the end of the horizon for ``r``, the reference's tack for ``v``), so that a sign
        change enters at the far end of the horizon and is planned for.
        ``"measured"``: the measured sign with hysteresis (changes only when the measured
        value has the other sign by more than the margin), the same for every stage.
    sign_lookahead
        Look-ahead (s) of the receding rule's turn direction: the last stage turns towards
        the reference this long after the end of the horizon, seen from the previous plan's
        last predicted state.
    sign_band_deg
        Dead band (deg) of the receding rule: the turn direction changes only when the
        reference point lies more than this off the course over ground, the tack only when
        the reference heading is more than this off the wind axis.
    sway_turn_deg
        Receding rule, sway: when the turn towards the reference bears away (turns the bow
        away from the wind) by more than this (deg), the newest stage's sway sign is the
        windward side: a turn sideslips the hull out of the turn, so bearing away reverses
        the leeway, and the leeward sign would forbid the turn. ``None``: always the
        leeway side of the reference's tack.
    gybe_turn_deg
        Receding rule, yaw rate: a turn towards the reference of more than this (deg) whose
        shorter way passes head to wind takes the other way, bearing away through the wind
        astern (a gybe). The sign-locked rows are unattainable head to wind, so a boat sent
        round the short way by an unplanned large turn (after passing its goal, or coming
        round again for a missed approach) luffs into the no-go zone and stalls there; a
        tack is the reference's or the tack pilot's decision, with the rows suspended.
        ``None`` (default): always the shorter way.
    turn_choice
        Which way the sign-locked yaw-rate rows let the boat turn. ``"schedule"`` (default):
        the receding rule's sign. ``"cheaper"``: the paper's ``|r| >= eps_r`` is two convex
        pieces, and where the schedule's piece binds (a yaw-rate row of stages 1..N has a
        multiplier above ``turn_choice_multiplier``: the solution sits at the floor and
        wants to turn the other way) the warm-started horizon is solved again with the
        other sign at every stage from 1; the other way is applied when its cost is lower by
        the fraction ``turn_choice_gain``, and then held for ``turn_choice_dwell`` seconds
        (no second choice meanwhile). A choice is reported as a ``turn_choice`` event.
    turn_choice_gain, turn_choice_dwell, turn_choice_multiplier
        See ``turn_choice``.
    during_tack
        ``"suspend"`` (default): the margin rows are off at the nodes within ``tack_pad``
        seconds of a planned tack switch of the reference (the planner's deliberate passage
        through the wind, which no thrust can accompany: every family is violated head to
        wind), so the controller can follow the plan's tacks; ``"keep"``: the paper's
        constraints at every node (the controller then refuses to tack).
    tack_pad
        Seconds before and after a planned switch during which the rows are off.
    soft
        Slack variables (L1 + small L2 penalty) that keep every solve feasible; the largest
        slack is reported. ``False`` imposes hard constraints.
    slack_l1, slack_l2
        Slack penalty weights (per unit of normalised margin and stage).
    resistance
        ``F_rh`` of the surge family: ``"table"`` (the model's hull-resistance table, the
        force the dynamics use) or ``"cubic"`` (the paper's least-squares cubic of it).
    surge_form
        The surge family: ``"applied"`` (the paper's: the applied input's thrust exceeds the
        resistance, which forbids easing the sheet to slow down) or ``"available"`` (the
        thrust at the best sheet exceeds it: the boat can still accelerate, whatever it
        applies now; :meth:`sailnav.analysis.margins.Margins.available_thrust`).
    surge_gate
        When the surge rows apply. ``"always"``: the paper's row at every stage.
        ``"attainable"``: only at the
        stages where the boat can still meet them, i.e. where the thrust at the best sheet
        exceeds the resistance at the stage's predicted state and wind (the ``available``
        form evaluated outside the solver, over the previous plan's predictions; at the
        measured state on the first step). In a lull, or luffing head to wind, no input
        restores surge authority: a row imposed there only buys slack, whose penalty bends
        the path towards more thrust (in the light gusty wind of the robustness matrix the
        surge row was violated for 46 of 60-75 s and the aware controller arrived 8-15 s
        after the baseline). ``"relaxed"``: the row at every stage, its requirement lowered
        by what the boat cannot attain there: the applied thrust must exceed the resistance
        less the shortfall of the thrust at the best sheet, ``tau - F_rh >= min(0,
        tau_best - F_rh)`` (same evaluation as ``"attainable"``). Where a sheet gives
        surge authority this is the paper's row; in a lull it asks for the best sheet
        instead of the impossible, and it moves continuously with the estimated wind
        rather than switching the row on and off. It is carried by a fractional gate
        ``1 / (1 + d)``, ``d`` the shortfall in the row's scale: the gated row ``gate g +
        1 - gate >= 0`` is exactly ``g >= -d`` (its slack is weighted by the gate).
        Gated or relaxed rows are counted in ``info.extra["surge_gated"]``. Default
        ``"relaxed"`` (with ``surge_relax_at = "tack"``), chosen on the robustness matrix
        at 20 paired seeds (``docs/tuning.md``); the paper's form is ``"always"``.
    surge_relax_at
        Where ``"relaxed"`` takes the thrust at the best sheet (default ``"tack"``).
        ``"stage"``: at the stage's
        predicted state. ``"close_hauled"``: at that state turned, where it points closer
        to the wind than the beat angle (``tacking.beat_angle_deg``), onto the close-hauled
        course of its tack, so that a boat pinched in a wind it could sail in keeps the
        paper's row (bearing away restores its thrust) while a lull or too much speed,
        which no course cures, still relaxes it. ``"pinch"``: as ``"close_hauled"``, but
        a stage inside the no-go zone (closer to the wind than ``tacking.enter_deg``:
        tacking, or in irons) is taken as it is, since no course near its heading cures it
        either. ``"tack"``: as ``"close_hauled"``, but a stage within ``surge_relax_pad``
        seconds of a planned tack or gybe of the reference (the controller's own included)
        is taken as it is: the turn passes through the no-go zone on purpose, so no course
        near its heading is the cure, while a pinch without a planned turn (a header) keeps
        the close-hauled evaluation whatever its angle.
    surge_relax_pad
        ``surge_relax_at = "tack"``: the time (s) on either side of a planned switch within
        which a stage is taken as it is. Default 3 s: a tack of the shipped yacht turns
        through the no-go zone (+-42.5 deg) at about 14 deg/s, about 3 s on each side of
        head to wind, and the rows are suspended only within ``tack_pad`` of it.
    surge_gate_margin
        How far (N) the thrust at the best sheet must fall short of the resistance before
        ``"attainable"`` switches a surge row off, or ``"relaxed"`` lowers it (by the
        shortfall beyond this band): a dead band against a measured wind whose noise moves
        the margin about 0 in light air.
    surge_sheets
        Sheets of the ``available`` form's maximum in the NMPC and in the gate (the analysis
        uses 30, 3 deg of angle of attack apart; every sheet is another evaluation of the
        sail forces in the NLP's derivatives, and 30 took minutes and 2.7 GB to compile).
    scales
        Normalisation overrides per family (defaults: ``eps_v``, ``eps_r``, 1 m/s for roll,
        100 N for surge); each margin row is divided by its scale.
    tacking
        The controller's own tack decision (:class:`TackSettings`).
    """

    sway: bool = True
    yaw_rate: bool = True
    roll: bool = True
    surge: bool = True
    eps_v: _upto(1.0, gt=True) = 0.005
    eps_r: _upto(1.0, gt=True) = 0.002
    form: Literal["sign_locked", "squared", "abs"] = "sign_locked"
    sign_rule: Literal["receding", "measured"] = "receding"
    sign_band_deg: _upto(90.0) = 0.5
    sign_lookahead: _upto(60.0) = 2.0
    sway_turn_deg: _upto(180.0) | None = 5.0
    gybe_turn_deg: _upto(180.0) | None = None
    turn_choice: Literal["schedule", "cheaper"] = "schedule"
    turn_choice_gain: _upto(1.0) = 0.05
    turn_choice_dwell: _upto(60.0) = 2.0
    turn_choice_multiplier: _upto(1e6) = 1.0
    during_tack: Literal["suspend", "keep"] = "suspend"
    tack_pad: _upto(60.0) = 1.0
    soft: bool = True
    slack_l1: _upto(1e8) = 100.0
    slack_l2: _upto(1e8) = 10.0
    resistance: Literal["table", "cubic"] = "table"
    surge_form: Literal["applied", "available"] = "applied"
    surge_gate: Literal["always", "attainable", "relaxed"] = "relaxed"
    surge_relax_at: Literal["stage", "close_hauled", "pinch", "tack"] = "tack"
    surge_relax_pad: _upto(60.0) = 3.0
    surge_gate_margin: _upto(1e5) = 0.0
    surge_sheets: Annotated[int, Field(ge=2, le=50)] = 8
    scales: dict[Family, _upto(1e6, gt=True)] = Field(default_factory=dict)
    tacking: TackSettings = TackSettings()


MAX_HORIZON = 50
"""Longest NMPC horizon (steps). The build time grows with it (about 20 s compiled at the
default 10; horizons near 200 took minutes); 50 steps is 10 s ahead at the paper's 0.2 s."""


class NMPCSettings(Strict):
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
    qpsol
        QP solver of ``sqpmethod`` and ``rti`` (one of :data:`QPSOLS`).
    max_iter
        Iteration cap per solve (real-time use); ``None``: the solver's default in
        :data:`MAX_ITER` (``rti`` takes one iteration per step, its cap applies to the full
        solves that (re)initialise it). An iterate stopped by the cap is applied when it
        satisfies the constraints to ``accept_tol``.
    max_iter_cold
        Iteration cap of a solve from a cold start (the first step, and the retry after a
        failed warm-started solve); ``None``: :data:`MAX_ITER_COLD`. Where the margins
        cannot all be met, the optimum pays slack far from the roll-out guess and takes
        10-20 SQP iterations to reach; with the warm cap every later step failed too.
    continue_iterations
        Iteration cap of the continuation of a warm-started solve that stopped at an iterate
        that is not applied (its constraint violation above ``accept_tol``): the solve
        resumes from that iterate, its primal point and multipliers, before the cold start
        from the roll-out is tried. 0: no continuation, straight to the cold start.
        Default 6: on the robustness matrix (10 paired seeds, aware NMPC) it cut the
        fallbacks from 216 to 15 in 440 runs with the same arrivals (``docs/tuning.md``).
    continue_chunk
        Iterations per call of the continuation: it resumes in calls of this many
        iterations, each from the last one's iterate and multipliers, and stops at the first
        iterate that is applied, up to ``continue_iterations`` in all; a chunk of
        ``continue_iterations`` or more is one call, judged at its end. ``None`` (default):
        the controller's own default, one call for the single-scenario NMPC and 2 (the warm
        solve's cap) for the multi-stage tree, whose iterations cost M times as much. On the
        robustness matrix (20 paired seeds, 10 of them held out) 2 gave both controllers
        the same arrivals as one call and halved the tree's p95 step (``docs/tuning.md``,
        "Continuing in short calls").
    line_search_steps
        ``sqpmethod``: backtracking steps of the line search (CasADi's default is 3, after
        which the full step is taken anyway; on the problems whose margins need slack that
        let the shooting gaps grow to 10-40 and the solve diverge).
    tol
        Primal tolerance: largest violation of the constraints (the shooting gaps in state
        units) at convergence.
    tol_du
        Dual tolerance (the Lagrangian's gradient; ipopt and fatrop: their overall scaled
        optimality error).
    min_step
        ``sqpmethod``: stop when the step's largest entry is below this (the iterate no
        longer moves; its dual residual may still be above ``tol_du``, which converges only
        linearly with a convexified Hessian). Applied when it satisfies ``accept_tol``.
    accept_tol
        Largest constraint violation of an iterate stopped early (iteration cap, stalled
        line search) that is still applied rather than counted as a failure. Default 0.02
        (shooting gaps of 2 cm, 1 deg, 0.02 m/s over one interval): in the comparison case's
        fast-turning wind the capped iterates of the baseline sit between 1e-3 and 1.5e-2, and
        1e-3 counted a quarter of its steps as failures.
    rti_accept_tol
        The same for a real-time iteration (one full QP step whose shooting gaps are the
        linearisation error); a worse one is replaced by a full solve in the same step.
    multiplier_limit
        Largest magnitude of a multiplier carried into a later solve (the next step's
        shifted warm start, or the continuation of a capped solve). A solve whose
        multipliers exceed it passes on its primal point with the multipliers of a cold
        start, and the step reports ``info.extra["multipliers_reset"]``. The Euler and
        exact Hessians are weighted by the constraint multipliers: in healthy steps of the
        robustness matrix the largest multiplier is 1e2-1e6, but a QP that piqp does not
        solve (stopped at its iteration cap, or declared infeasible although it is
        feasible) leaves 1e10-1e39, and ``sqpmethod`` takes that step regardless. Carried
        on, such multipliers make every later Hessian as large, the QPs keep failing and
        the applied iterates carry slacks of 1e4-1e12 (``docs/nmpc.md``, "Multipliers
        that blow up"). ``None``: no limit.
    cold_slacks
        The slacks of a cold start (the first step, a retry after a failed solve): ``"zero"``
        (the model's roll-out with every slack 0, so the solve starts as infeasible as the
        roll-out violates the soft rows) or ``"feasible"`` (each slack at its row's
        shortfall on the roll-out: a feasible start of the soft problem). The multi-stage
        tree keeps ``"zero"``.
    hessian
        ``"exact"`` Lagrangian Hessian (convexified by eigenvalue clipping in sqpmethod) or
        ``"gauss-newton"`` (the cost's constant Hessian; cheap but it ignores the curvature
        of the dynamics, which the sail's thrust maximum makes essential: it cycles on the
        tracking problems here, see ``docs/nmpc.md``).
    jit
        Compile the NLP's functions to C with the system compiler, cached on disk by a hash
        of the problem; falls back to the interpreter when no compiler is found.
    delta_r_max, delta_s_bar_min, delta_s_bar_max
        Input bounds (rad): ``|delta_r| <= delta_r_max``, sheet in ``[min, max]``.
    terminal_radius
        Terminal set X_f: the final predicted position within this distance (m, per axis)
        of the reference's final position (soft).
    angle_term
        What the reference angle is compared with: ``"heading"`` (default: the heading
        ``psi``, as :class:`~sailnav.control.base.ReferenceWindow` defines its angle) or
        ``"course"`` (the course over ground, heading plus leeway
        ``atan(v cos(phi) / sqrt(u^2 + u_0^2))`` with ``u_0 = leeway_speed``). The planner's
        reference angle is a point-mass course, and holding the heading on it makes the boat
        drift off the path by its leeway: scenarios use ``"course"`` unless their file says
        otherwise (:meth:`sailnav.study.scenario.ControllerSpec.nmpc_settings`). It costs
        solve time: on the benchmark's close-hauled leg median 5.4 ms and p95 15.5 ms
        against 4.0 and 8.7 ms (RMSE 0.71 m against 0.96 m).
    leeway_speed
        ``u_0`` (m/s) of the regularised leeway angle: keeps it smooth and bounded when the
        surge speed is small or negative (in a stalled tack).
    wind
        Wind over the horizon: ``"hold"`` (the measured value) or ``"forecast"`` (the wind
        model's expectation, when the closed loop provides one).
    constraints
        The controllability constraints; ``None`` gives the baseline NMPC (paper's eq 2).
    """

    dt: _upto(2.0, gt=True) = 0.2
    horizon: Annotated[int, Field(ge=1, le=MAX_HORIZON)] = 10
    rk4_steps: Annotated[int, Field(ge=1, le=20)] = 1
    solver: Literal["sqpmethod", "fatrop", "ipopt", "rti"] = "sqpmethod"
    qpsol: Literal["piqp", "qrqp", "hpipm", "osqp"] = "piqp"
    max_iter: Annotated[int, Field(ge=1, le=1000)] | None = None
    max_iter_cold: Annotated[int, Field(ge=1, le=1000)] | None = None
    continue_iterations: Annotated[int, Field(ge=0, le=1000)] = 6
    continue_chunk: Annotated[int, Field(ge=1, le=1000)] | None = None
    line_search_steps: Annotated[int, Field(ge=1, le=100)] = 10
    tol: Tol = 1e-4
    tol_du: Tol = 1e-3
    min_step: Tol = 1e-4
    accept_tol: _upto(10.0, gt=True) = 2e-2
    rti_accept_tol: _upto(10.0, gt=True) = 5e-2
    multiplier_limit: Annotated[float, Field(gt=0, allow_inf_nan=False)] | None = 1e8
    cold_slacks: Literal["zero", "feasible"] = "zero"
    hessian: Literal["exact", "euler", "gauss-newton"] = "euler"
    jit: bool = False
    weights: Weights = Weights()
    delta_r_max: Annotated[float, Field(gt=0, le=1.5708)] = 1.0471975511965976
    delta_s_bar_min: Annotated[float, Field(ge=0, le=1.5708)] = 0.0
    delta_s_bar_max: Annotated[float, Field(gt=0, le=1.5708)] = 1.5707963267948966
    terminal_radius: _upto(1000.0, gt=True) = 5.0
    angle_term: Literal["heading", "course"] = "heading"
    leeway_speed: _upto(10.0, gt=True) = 0.5
    wind: Literal["hold", "forecast"] = "hold"
    constraints: ConstraintSettings | None = None

    @field_validator("delta_s_bar_max")
    @classmethod
    def _sheet_bounds(cls, v: float, info: ValidationInfo) -> float:
        lo = info.data.get("delta_s_bar_min")
        if lo is not None and not v > lo:
            raise ValueError(f"must be above delta_s_bar_min = {lo} (the allowed sheet range "
                             f"[delta_s_bar_min, delta_s_bar_max] is empty: no input is "
                             "admissible)")
        return v

    @property
    def iteration_cap(self) -> int:
        """``max_iter``, or the solver's default."""
        return self.max_iter if self.max_iter is not None else MAX_ITER[self.solver]

    @property
    def cold_iteration_cap(self) -> int:
        """``max_iter_cold``, or the solver's default in :data:`MAX_ITER_COLD`."""
        if self.max_iter_cold is not None:
            return self.max_iter_cold
        return max(MAX_ITER_COLD[self.solver], self.iteration_cap)

    @property
    def aware(self) -> bool:
        """Whether any controllability constraint is on."""
        c = self.constraints
        return c is not None and (c.sway or c.yaw_rate or c.roll or c.surge)


def parse_nmpc_settings(data: dict | NMPCSettings | None, source: str = "<settings>"
                        ) -> NMPCSettings:
    """Validate a mapping (e.g. a TOML table) into :class:`NMPCSettings`.

    Raises
    ------
    ConfigError
        Naming ``source``, the key and what is allowed.
    """
    return parse_table(NMPCSettings, data, source, "NMPC settings")


def parse_table(model: type, data: object, source: str, what: str) -> object:
    """``data`` as settings of type ``model``.

    The defaults for ``None``, an instance as it is, a mapping validated
    (:func:`sailnav.errors.validate_mapping`); anything else is a ConfigError naming
    ``source`` and ``what`` the table holds.
    """
    if data is None:
        return model()
    if isinstance(data, model):
        return data
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: {what} must be a table, got {type(data).__name__}",
                          source=source)
    return validate_mapping(model, data, source)
