"""do-mpc as a peer in the NMPC benchmark: the same leg, model, cost and bounds, in lockstep.

do-mpc (https://www.do-mpc.com, a benchmark-only dependency: ``pip install sailnav[bench]``)
gets its right-hand side from :class:`~sailnav.model.yacht.YachtModel` (the smooth variant
sailnav's NMPC predicts with) and the margins of the paper's eq 20 from
:func:`sailnav.control.constraints.controllability_margins`, never a re-typed equation.

Made equal: the prediction model, the horizon (10) and sampling time (0.2 s), the tracking
weights (x, y, heading, surge speed; the terminal weight on the last node), the input and
input-rate weights, the input bounds and the roll bound, the reference, the wind held over
the horizon, the margin rows (the same function, the same sign schedule and row gates: a
sailnav controller solves the same problem from the do-mpc loop's own state at every step and
hands over its schedule), the slack's L1 weight, and the compilation (``--no-jit``: both
interpreted). Each controller drives its own plant; all are advanced together (lockstep) at
the same times with the same wind samples, and every ratio comes from that one run.

What differs: do-mpc solves with IPOPT (MUMPS, its default options: tol 1e-8, no iteration
cap, IPOPT's cold barrier start from the previous solution, not shifted) where sailnav uses
SQP (piqp QPs, Euler Hessian, 2 iterations warm-started from the shifted primal-dual
solution); do-mpc discretises with orthogonal collocation (Radau, degree 2, states at the
collocation points are variables) where sailnav shoots with one RK4 step per interval
(``--rk4`` gives do-mpc sailnav's own RK4 step as a discrete model); do-mpc's soft
constraints are L1 only (sailnav adds ``slack_l2 = 10`` times the squared slack); do-mpc
imposes the rows at stages 0..N-1 (sailnav also at stage N) and has no soft terminal box
(sailnav's 5 m box, inactive on this leg: its largest terminal slack is printed); the
aware controller's tack pilot is sailnav's alone (it never acts on this leg: a 50 deg
reference is sailable).

The robust multi-stage MPCs: do-mpc's (n_robust = 1, wind-direction branches
``0, +-sigma sqrt(tau)`` held over the horizon, equal weights) next to sailnav's
:class:`~sailnav.control.multistage.MultistageNMPC` (M = 3, robust horizon 1, the same
sigma and tau, zero drift; its Gauss-Hermite branches ``0, +-sqrt(3) sigma sqrt(tau)`` with
weights 2/3, 1/6, 1/6, ramped in over tau). Made equal: sigma, tau, M, the robust
horizon, the model, cost and rows of each tree's branches. The branch rule differs (and is
printed): do-mpc's equal-weight offsets have the variance ``2/3 sigma^2 tau``, sailnav's
nodes the direction increment's own ``sigma^2 tau``.

Usage::

    python benchmarks/bench_dompc.py [--no-jit] [--rk4] [--sigma-deg 5] [--tau 2]
                                     [--no-multistage] [--t-end 45]
"""

from __future__ import annotations

import argparse
import time
import warnings
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from bench_nmpc import GOAL, TWS, Case, leg

from sailnav.control.base import ReferenceWindow
from sailnav.control.multistage import MultistageNMPC
from sailnav.control.nmpc import NMPC
from sailnav.control.ocp import stage_dynamics
from sailnav.control.settings import NMPCSettings, parse_nmpc_settings
from sailnav.model.yacht import STATE_NAMES, YachtModel
from sailnav.sim.simulate import Plant

__all__ = ["DoMPC", "Loop", "Robust", "StepRecord", "comparison_case", "lockstep", "main", "stats"]

INPUTS = ("delta_r", "delta_s_bar")
ROLL_MAX = np.deg2rad(80.0)  # the NLP's roll bound (sailnav.control.ocp)


def _import_do_mpc():
    """do-mpc, quietly (its optional features warn on import)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import do_mpc
    return do_mpc


@dataclass(frozen=True)
class Robust:
    """do-mpc's robust multi-stage MPC: wind-direction branches at the first node.

    The branches offset the wind's direction by ``0`` (nominal, first) and ``+-sigma
    sqrt(tau)``: the direction increment's standard deviation over ``tau`` seconds for a
    direction with volatility ``sigma`` (rad/sqrt(s)). ``n_robust`` stages branch; every
    branch weighs alike (do-mpc's scenario weights).
    """

    sigma: float
    tau: float
    n_robust: int = 1

    @property
    def offsets(self) -> np.ndarray:
        """Direction offsets (rad) of the branches, the nominal first."""
        d = self.sigma * np.sqrt(self.tau)
        return np.array([0.0, d, -d])


@dataclass
class StepRecord:
    """What one controller step reports."""

    u: np.ndarray
    solve_time: float
    solver_time: float
    success: bool
    iterations: int
    info: dict = field(default_factory=dict)


class DoMPC:
    """do-mpc's MPC on the yacht model with sailnav's cost, bounds and (optionally) margins.

    Parameters
    ----------
    model
        The yacht; do-mpc predicts with its smooth variant (as sailnav's NMPC does).
    settings
        sailnav's NMPC settings (horizon, sampling time, weights, bounds, slack weight).
    margin_fn
        The controllability margins ``g(x, u, w, sign)`` (>= 0 wanted), or ``None``.
    robust
        Multi-stage branches, or ``None`` for the standard MPC.
    discretization
        ``"collocation"`` (do-mpc's default for a continuous model) or ``"rk4"`` (a discrete
        model: sailnav's RK4 shooting step).
    jit
        Compile do-mpc's NLP with sailnav's cached compiler (``compiled_nlpsol``).
    """

    def __init__(self, model: YachtModel, settings: NMPCSettings | dict | None = None,
                 margin_fn: ca.Function | None = None, robust: Robust | None = None,
                 discretization: str = "collocation", jit: bool = False):
        do_mpc = _import_do_mpc()
        st = parse_nmpc_settings(settings)
        if st.angle_term != "heading":
            raise ValueError("only angle_term = 'heading' is mirrored in do-mpc")
        self.settings = st
        self.robust = robust
        self.n_m = 0 if margin_fn is None else int(margin_fn.size1_out(0))
        pm = model.smooth_variant
        n = st.horizon
        kind = "discrete" if discretization == "rk4" else "continuous"
        m = do_mpc.model.Model(kind, "SX")
        xs = [m.set_variable("_x", name) for name in STATE_NAMES]
        us = [m.set_variable("_u", name) for name in INPUTS]
        tv = {name: m.set_variable("_tvp", name) for name in
              ("ref_x", "ref_y", "ref_psi", "ref_speed", "V_tw", "alpha_tw", "sign_v",
               "sign_r")}
        gate = m.set_variable("_tvp", "gate", shape=(self.n_m, 1)) if self.n_m else None
        x, u = ca.vertcat(*xs), ca.vertcat(*us)
        alpha = tv["alpha_tw"]
        if robust is not None:
            alpha = alpha + m.set_variable("_p", "dalpha")
        w = ca.vertcat(tv["V_tw"], alpha)
        uu = ca.vertcat(u, *([0] if pm.nu == 3 else []))
        if kind == "continuous":
            rhs = pm.f(x, uu, w, ca.DM.zeros(4))
        else:
            phi = stage_dynamics(pm, st.dt, st.rk4_steps)
            rhs = phi(ca.vertcat(x, u), u, w)[:8]
        for i, name in enumerate(STATE_NAMES):
            m.set_rhs(name, rhs[i])
        m.setup()
        self.tvp_names = [name for name in m.tvp.keys() if name != "default"]
        # the MPC's expressions use the model's symbols after setup
        xs = [m.x[name] for name in STATE_NAMES]
        us = [m.u[name] for name in INPUTS]
        tv = {name: m.tvp[name] for name in tv}
        x, u = ca.vertcat(*xs), ca.vertcat(*us)
        gate = m.tvp["gate"] if self.n_m else None
        alpha = tv["alpha_tw"] + (m.p["dalpha"] if robust is not None else 0)
        w = ca.vertcat(tv["V_tw"], alpha)

        mpc = do_mpc.controller.MPC(m)
        mpc.settings.n_horizon = n
        mpc.settings.t_step = st.dt
        mpc.settings.supress_ipopt_output()
        mpc.settings.nlpsol_opts["record_time"] = True  # IPOPT's own time, in its stats
        if robust is not None:
            mpc.settings.n_robust = robust.n_robust
        wt = st.weights

        def track(weight: float) -> ca.SX:
            return weight * (wt.x * (xs[0] - tv["ref_x"]) ** 2 + wt.y * (xs[1] - tv["ref_y"]) ** 2
                             + wt.psi * (xs[3] - tv["ref_psi"]) ** 2
                             + wt.speed * (xs[4] - tv["ref_speed"]) ** 2)

        # do-mpc sums the stage cost over nodes 0..N-1: node 0 is the measured state (a
        # constant), so the optimum is sailnav's (nodes 1..N-1, the terminal weight at N).
        lterm = track(1.0) + wt.delta_r * us[0] ** 2 + wt.delta_s_bar * us[1] ** 2
        mpc.set_objective(lterm=lterm, mterm=track(wt.terminal))
        mpc.set_rterm(delta_r=wt.rate_delta_r, delta_s_bar=wt.rate_delta_s_bar)
        mpc.bounds["lower", "_u", "delta_r"] = -st.delta_r_max
        mpc.bounds["upper", "_u", "delta_r"] = st.delta_r_max
        mpc.bounds["lower", "_u", "delta_s_bar"] = st.delta_s_bar_min
        mpc.bounds["upper", "_u", "delta_s_bar"] = st.delta_s_bar_max
        mpc.bounds["lower", "_x", "phi"] = -ROLL_MAX
        mpc.bounds["upper", "_x", "phi"] = ROLL_MAX
        if self.n_m:
            c = st.constraints
            g = margin_fn(x, u, w, ca.vertcat(tv["sign_v"], tv["sign_r"]))
            gated = gate * g + (1 - gate)  # a row whose gate is 0 reads 1 (as sailnav's)
            mpc.set_nl_cons("margins", -gated, ub=0.0, soft_constraint=bool(c.soft),
                            penalty_term_cons=float(c.slack_l1))
        self._tvp = mpc.get_tvp_template()
        # flat indices (N + 1, size) of every time-varying parameter in the template
        self._tvp_idx = {name: np.array([self._tvp.f["_tvp", k, name] for k in range(n + 1)])
                         for name in self.tvp_names}
        mpc.set_tvp_fun(lambda t_now: self._tvp)
        if robust is not None:
            mpc.set_uncertainty_values(dalpha=robust.offsets)
        t0 = time.perf_counter()
        mpc.setup()
        self.build_mode = "interpreted"
        if jit:
            from sailnav.control.compile import compiled_nlpsol

            # do-mpc's compile_nlp stops with a NameError after gcc: the library is built
            # (with do-mpc's -O1) and loaded by sailnav's cache instead
            mpc.S, self.build_mode = compiled_nlpsol("dompc", "ipopt", mpc.nlp,
                                                     dict(mpc.settings.nlpsol_opts),
                                                     flags=("-O1",))
        self.build_time = time.perf_counter() - t0
        self.mpc = mpc
        self._eps_idx = self._used_slacks() if self.n_m else None
        self.n_w = int(mpc.nlp["x"].numel())
        self.n_g = int(mpc.nlp["g"].numel())
        self.dt = st.dt
        self.horizon_times = st.dt * np.arange(n + 1)

    def _used_slacks(self) -> np.ndarray:
        """Indices of the slacks the scenario tree uses; the others are fixed at 0.

        do-mpc 5.1.2 creates a slack per stage and scenario, also for the scenarios that do
        not exist yet at the first stages of a tree (two of the three at the first node with
        ``n_robust = 1``). Those appear in no row and no cost, so IPOPT's barrier drives them
        towards infinity (1e5 after a few steps, more iterations each solve); their upper
        bound is set to 0.
        """
        mpc, used = self.mpc, []
        n_sc = mpc.scenario_tree["n_scenarios"]
        n_max = max(n_sc)
        for k in range(self.settings.horizon):
            for sc in range(n_max):
                if sc < n_sc[k]:
                    used.extend(mpc.opt_x.f["_eps", k, sc])
                else:
                    mpc._ub_opt_x["_eps", k, sc] = 0.0  # the bounds solve() passes to IPOPT
        return np.asarray(used, dtype=int)

    def reset(self, x0: np.ndarray, u0: np.ndarray) -> None:
        """Initial state, the input applied before the first step, and do-mpc's guess."""
        self.mpc.reset_history()
        self.mpc.x0 = np.asarray(x0, dtype=float)
        self.mpc.u0 = np.asarray(u0, dtype=float)[:2]
        self.mpc.set_initial_guess()
        self.mpc.flags["initial_run"] = False

    def reference(self, reference: ReferenceWindow, t: float, psi: float) -> np.ndarray:
        """The reference over the horizon, its heading on the branch nearest ``psi``.

        The same preparation as sailnav's NMPC (unwrapped, shifted by whole turns).
        """
        ref = np.array(reference.sample(t + self.horizon_times), dtype=float)
        ref[:, 2] = np.unwrap(ref[:, 2])
        ref[:, 2] += 2 * np.pi * np.round((psi - ref[0, 2]) / (2 * np.pi))
        return ref

    def step(self, x: np.ndarray, t: float, reference: ReferenceWindow, wind: np.ndarray,
             signs: np.ndarray | None = None, gate: np.ndarray | None = None) -> StepRecord:
        """One do-mpc step from state ``x``; ``signs`` (2, N + 1), ``gate`` (n_m, N + 1)."""
        t0 = time.perf_counter()
        x = np.asarray(x, dtype=float).ravel()
        ref = self.reference(reference, t, x[3])
        n1 = len(self.horizon_times)
        signs = np.ones((2, n1)) if signs is None else np.asarray(signs, dtype=float)
        cols = {"ref_x": ref[:, 0], "ref_y": ref[:, 1], "ref_psi": ref[:, 2],
                "ref_speed": ref[:, 3], "V_tw": np.full(n1, wind[0]),
                "alpha_tw": np.full(n1, wind[1]), "sign_v": signs[0], "sign_r": signs[1]}
        if gate is None:
            gate = np.ones((self.n_m, n1))
        vals = np.zeros(self._tvp.shape[0])
        for name in self.tvp_names:
            vals[self._tvp_idx[name]] = (np.asarray(gate, dtype=float).T if name == "gate"
                                         else cols[name][:, None])
        self._tvp.master = ca.DM(vals)
        u = np.asarray(self.mpc.make_step(x)).ravel()
        elapsed = time.perf_counter() - t0
        stats = self.mpc.solver_stats
        slack = (float(np.max(np.asarray(self.mpc.opt_x_num.master).ravel()[self._eps_idx]))
                 if self.n_m else 0.0)
        return StepRecord(u=u, solve_time=elapsed, solver_time=float(stats.get("t_wall_total",
                          np.nan)), success=bool(stats.get("success", False)),
                          iterations=int(stats.get("iter_count", 0)), info={"slack": slack})


def comparison_case(model: YachtModel, t_end: float = 45.0) -> Case:
    """bench_nmpc's comparison leg: goal (80, 0) m, 50 deg off a 4 m/s wind, port tack."""
    return leg(model, "comparison", 50.0, 0.0, +1, t_end)


def _gates(info: object, families: tuple[str, ...], n1: int) -> np.ndarray:
    """The row gates sailnav used at a step (its rule when it reports none)."""
    active = info.extra.get("margin_active")
    if active is not None:
        return np.asarray(active, dtype=float).T
    gate = np.ones((len(families), n1))
    gate[[i for i, f in enumerate(families) if f != "surge"], 0] = 0.0
    return gate


@dataclass
class Loop:
    """One controller in the lockstep run: its own plant state and records."""

    label: str
    ctrl: object
    shadow: NMPC | None = None
    x: np.ndarray | None = None
    u_prev: np.ndarray | None = None
    alive: bool = True
    rec: dict = field(default_factory=lambda: {k: [] for k in (
        "time", "solver_time", "iters", "ok", "err", "du", "slack", "terminal_slack")})


def lockstep(model: YachtModel, case: Case, loops: list[Loop]) -> list[Loop]:
    """Advance every loop together over ``case``: same times, same wind, same reference.

    A sailnav :class:`NMPC` steps as it does in ``bench_nmpc``; a :class:`DoMPC` takes the
    sign schedule and row gates of its ``shadow`` (a sailnav NMPC solving the same problem
    from the do-mpc loop's state and previous input; its input is only compared, ``du``).
    """
    plant = Plant(model, case.wind)
    dt = loops[0].ctrl.dt
    for lp in loops:
        lp.x, lp.u_prev = case.x0.copy(), case.u0.copy()
        if isinstance(lp.ctrl, NMPC):
            lp.ctrl.reset()
            lp.ctrl.set_previous_input(case.u0)
        else:
            lp.ctrl.reset(case.x0, case.u0)
        if lp.shadow is not None:
            lp.shadow.reset()
    t = 0.0
    for _ in range(int(round(case.t_end / dt))):
        w = case.wind(np.array([t]))[0]
        r = case.reference.sample([t])[0]
        for lp in loops:
            if not lp.alive:
                continue
            if isinstance(lp.ctrl, NMPC):
                u, info = lp.ctrl.step(lp.x, t, case.reference, w)
                rec = StepRecord(u, info.solve_time, info.solve_time, info.success,
                                 info.iterations)
                slack = info.max_slack
                tslack = info.extra.get("terminal_slack", 0.0)
                du = np.nan
            else:
                signs = gate = None
                du = np.nan
                if lp.shadow is not None:
                    lp.shadow.set_previous_input(lp.u_prev)
                    u_s, info_s = lp.shadow.step(lp.x, t, case.reference, w)
                    if lp.ctrl.n_m:
                        signs = info_s.extra["signs"]
                        gate = _gates(info_s, lp.shadow.families, signs.shape[1])
                rec = lp.ctrl.step(lp.x, t, case.reference, w, signs, gate)
                u = rec.u
                if lp.shadow is not None:
                    du = float(np.max(np.abs(np.rad2deg(u - u_s))))
                slack, tslack = rec.info["slack"], np.nan
            lp.rec["time"].append(rec.solve_time)
            lp.rec["solver_time"].append(rec.solver_time)
            lp.rec["iters"].append(rec.iterations)
            lp.rec["ok"].append(rec.success)
            lp.rec["err"].append(np.hypot(lp.x[0] - r[0], lp.x[1] - r[1]))
            lp.rec["du"].append(du)
            lp.rec["slack"].append(slack)
            lp.rec["terminal_slack"].append(tslack)
            lp.u_prev = np.asarray(u, dtype=float)
            lp.x, status, _, _ = plant.advance(lp.x, u, t, dt)
            if status is not None:
                lp.alive = False
        t += dt
    return loops


def stats(lp: Loop) -> dict:
    """Per-step statistics of one loop (times in ms)."""
    r = {k: np.asarray(v, dtype=float) for k, v in lp.rec.items()}
    t = r["time"] * 1e3
    return {"med": np.median(t), "p95": np.percentile(t, 95), "max": t.max(),
            "solver_med": np.median(r["solver_time"]) * 1e3,
            "it_med": np.median(r["iters"]), "ok": 100 * r["ok"].mean(),
            "rmse": float(np.sqrt(np.mean(r["err"] ** 2))),
            "du_med": np.nanmedian(r["du"]) if np.isfinite(r["du"]).any() else np.nan,
            "du_max": np.nanmax(r["du"]) if np.isfinite(r["du"]).any() else np.nan,
            "goal": float(np.hypot(*(lp.x[:2] - GOAL))), "steps": len(t), "alive": lp.alive,
            "slack": float(np.nanmax(r["slack"], initial=0.0)),
            "tslack": (np.nanmax(r["terminal_slack"]) if np.isfinite(r["terminal_slack"]).any()
                       else np.nan)}


HEADER = (f"{'controller':<34} {'med':>6} {'p95':>6} {'max':>7} {'ipopt':>6} {'it med':>6} "
          f"{'ok %':>6} {'RMSE m':>7} {'du med':>6} {'du max':>6} {'goal m':>6} {'slack':>6}  "
          "build")


def row(lp: Loop, build: str) -> str:
    """One table row."""
    s = stats(lp)
    solver = f"{s['solver_med']:6.1f}" if isinstance(lp.ctrl, DoMPC) else f"{'':>6}"
    end = "" if s["alive"] else f"  (plant stopped after {s['steps']} steps)"
    du = (f"{s['du_med']:6.2f} {s['du_max']:6.2f}" if np.isfinite(s["du_med"])
          else f"{'':>6} {'':>6}")
    return (f"{lp.label:<34} {s['med']:6.1f} {s['p95']:6.1f} {s['max']:7.1f} {solver} "
            f"{s['it_med']:6.0f} {s['ok']:6.1f} {s['rmse']:7.2f} {du} {s['goal']:6.2f} "
            f"{s['slack']:6.2f}  "
            f"{build}{end}")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-jit", action="store_true", help="interpreted solvers (both)")
    ap.add_argument("--rk4", action="store_true",
                    help="do-mpc on a discrete model: sailnav's RK4 step (no collocation)")
    ap.add_argument("--sigma-deg", type=float, default=5.0,
                    help="direction volatility of the multi-stage branches, deg/sqrt(s)")
    ap.add_argument("--tau", type=float, default=None,
                    help="branch spread time (s); default: the horizon, N dt")
    ap.add_argument("--no-multistage", action="store_true")
    ap.add_argument("--t-end", type=float, default=45.0)
    args = ap.parse_args(argv)
    do_mpc = _import_do_mpc()
    jit = not args.no_jit
    model = YachtModel()
    case = comparison_case(model, args.t_end)
    disc = "rk4" if args.rk4 else "collocation"
    base = NMPCSettings(jit=jit)
    aware = NMPCSettings(jit=jit, constraints={})
    tau = args.tau if args.tau is not None else base.dt * base.horizon
    robust = Robust(np.deg2rad(args.sigma_deg), tau)
    print(f"== do-mpc {do_mpc.__version__} vs sailnav NMPC, lockstep on the comparison leg: "
          f"{case.info['twa_deg']:.0f} deg off a {TWS} m/s wind, reference "
          f"{case.info['speed']:.2f} m/s, goal {GOAL.tolist()} m, {case.t_end:.0f} s, "
          f"{'compiled' if jit else 'interpreted'}; do-mpc: {disc}, IPOPT/MUMPS defaults")
    print("times in ms per step (do-mpc: make_step wall time; 'ipopt': IPOPT's own); du: "
          "largest input difference (deg) to sailnav's solve of the same problem "
          "(same state and previous input)")

    def build(label: str, fn: object) -> tuple[object, str]:
        t0 = time.perf_counter()
        ctrl = fn()
        mode = getattr(ctrl, "build_mode", "")
        return ctrl, f"{mode}, {time.perf_counter() - t0:.1f} s"

    builds: dict[str, str] = {}
    ctrls: dict[str, object] = {}
    specs = [("sailnav baseline (sqpmethod)", lambda: NMPC(model, base)),
             ("sailnav eq-20 (sqpmethod)", lambda: NMPC(model, aware))]
    for label, fn in specs:
        ctrls[label], builds[label] = build(label, fn)
    margin_fn = ctrls["sailnav eq-20 (sqpmethod)"].margin_fn
    d_specs = [("do-mpc baseline", None, None), ("do-mpc eq-20", margin_fn, None)]
    if not args.no_multistage:
        # the branches of do-mpc's tree: given statistics, not the online estimate
        tree = {"branches": 3, "robust_horizon": 1, "tau": tau, "statistics": "scenario"}
        for label, st in (("sailnav multi-stage baseline", base),
                          ("sailnav multi-stage eq-20", aware)):
            ctrls[label], builds[label] = build(
                label, lambda s_=st: MultistageNMPC(model, s_, tree))
            ctrls[label].use_wind_statistics(0.0, robust.sigma)
        d_specs += [("do-mpc multi-stage baseline", None, robust),
                    ("do-mpc multi-stage eq-20", margin_fn, robust)]
    for label, mfn, rb in d_specs:
        settings = aware if mfn is not None else base
        ctrls[label], builds[label] = build(label, lambda s=settings, f=mfn, r=rb: DoMPC(
            model, s, f, r, disc, jit))
    loops = []
    for label, ctrl in ctrls.items():
        shadow = None
        if isinstance(ctrl, DoMPC):
            shadow = NMPC(model, aware if ctrl.n_m else base)
        loops.append(Loop(label, ctrl, shadow))
    for lp in loops:
        if isinstance(lp.ctrl, DoMPC):
            builds[lp.label] += f", NLP {lp.ctrl.n_w} vars {lp.ctrl.n_g} rows"
    t0 = time.perf_counter()
    lockstep(model, case, loops)
    print(f"(lockstep run: {time.perf_counter() - t0:.0f} s wall)")
    print(HEADER)
    for lp in loops:
        print(row(lp, builds[lp.label]))
    s = {lp.label: stats(lp) for lp in loops}
    print("\nratios from this run (do-mpc / sailnav):")
    for d_label, s_label in (("do-mpc baseline", "sailnav baseline (sqpmethod)"),
                             ("do-mpc eq-20", "sailnav eq-20 (sqpmethod)")):
        a, b = s[d_label], s[s_label]
        print(f"  {d_label:<16} / {s_label:<28} median {a['med'] / b['med']:5.1f}x, p95 "
              f"{a['p95'] / b['p95']:5.1f}x, max {a['max'] / b['max']:5.1f}x, RMSE "
              f"{a['rmse'] / b['rmse']:4.2f}x ({a['med']:.1f} vs {b['med']:.1f} ms median)")
    if not args.no_multistage:
        print(f"multi-stage (n_robust = {robust.n_robust}, direction branches 0, +-"
              f"{np.rad2deg(robust.offsets[1]):.1f} deg = sigma {args.sigma_deg:g} deg/sqrt(s)"
              f" x sqrt({tau:g} s), equal weights) against sailnav's (M = 3, Gauss-Hermite "
              f"nodes 0, +-{np.rad2deg(np.sqrt(3) * robust.offsets[1]):.1f} deg, weights "
              "2/3, 1/6, 1/6, ramped in over tau), and each against the deterministic ones:")
        for d_label, s_label in (("do-mpc multi-stage baseline", "sailnav multi-stage baseline"),
                                 ("do-mpc multi-stage eq-20", "sailnav multi-stage eq-20"),
                                 ("sailnav multi-stage baseline", "sailnav baseline (sqpmethod)"),
                                 ("sailnav multi-stage eq-20", "sailnav eq-20 (sqpmethod)"),
                                 ("do-mpc multi-stage baseline", "do-mpc baseline"),
                                 ("do-mpc multi-stage eq-20", "do-mpc eq-20")):
            a, b = s[d_label], s[s_label]
            print(f"  {d_label:<28} / {s_label:<28} median {a['med'] / b['med']:5.1f}x, "
                  f"RMSE {a['rmse'] / b['rmse']:4.2f}x ({a['med']:.1f} vs {b['med']:.1f} ms)")
    tslack = max(s[k]["tslack"] for k in s if k.startswith("sailnav"))
    shooting = ("the same RK4 shooting step (a discrete do-mpc model)" if args.rk4
                else "collocation (Radau, degree 2) vs RK4 shooting")
    print(f"\nmade equal: prediction model (YachtModel.smooth_variant), N = {base.horizon}, "
          f"dt = {base.dt} s, tracking / input / input-rate / terminal weights, input and "
          "roll bounds, reference, wind held over the horizon, the eq-20 rows (same function,"
          f" sign schedule and gates), slack L1 weight {aware.constraints.slack_l1:g}, "
          + ("compiled C for both (cached; sailnav -O2, do-mpc its own -O1)" if jit
             else "interpreted, both"))
    print("differs: IPOPT/MUMPS (tol 1e-8, no cap, unshifted warm start) vs SQP (piqp, "
          f"{base.iteration_cap} iterations, shifted primal-dual warm start); {shooting}; do-mpc's "
          "slack is L1 only (sailnav + 10 s^2), its rows sit at stages 0..N-1 (sailnav "
          f"0..N), no terminal box (sailnav's largest terminal slack here: {tslack:.3f} m)")


if __name__ == "__main__":
    main()
