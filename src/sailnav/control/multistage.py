"""The multi-stage (scenario-tree) NMPC: one first input for M wind branches.

:class:`MultistageNMPC` is an :class:`~sailnav.control.nmpc.NMPC` whose problem is the tree
of :func:`~sailnav.control.multistage_ocp.build_multistage_ocp`: M copies of the NMPC's OCP,
each predicting with its own wind (Gauss-Hermite branches of the direction increment, and
optionally of the speed, :mod:`sailnav.control.branches`), tied by non-anticipativity of
the first ``robust_horizon`` inputs. Everything else is the NMPC's own code path: the sign
schedule and the gates of the margin rows (computed on the branches' mean wind, shared by
every branch), the tack pilot, the reference handling, the warm-started solve with its cold
retry, the acceptance test (every hard row of every branch, the non-anticipativity rows
included) and the fallback to the plan of the last applied solution.

The branch winds are parameters, so one build serves every drift and volatility: the
statistics come from a :class:`~sailnav.wind.estimator.RollingWindEstimator` fed the
measured wind every step (``statistics = "online"``, the default; during the warm-up the
``prior``, by default none: the held wind in every branch) or from the scenario
(:meth:`MultistageNMPC.use_wind_statistics`, set per run).

The warm start shifts every branch's primal and duals by one stage (the tree shift: branch
``b`` of the new tree starts from branch ``b`` of the previous solution, one stage on; its
last stage propagated with the model in its own wind). The plan the fallback replays and the
prediction reported in ``info`` are the central branch's (the largest weight: the mean
direction).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from sailnav.control.base import ReferenceWindow, StepInfo
from sailnav.control.branches import (
    WindBranches,
    direction_branches,
    speed_branches,
    wind_branches,
)
from sailnav.control.multistage_ocp import MultistageOCP, build_multistage_ocp
from sailnav.control.multistage_settings import MultistageSettings, parse_multistage_settings
from sailnav.control.nmpc import NMPC, SolveResult
from sailnav.control.ocp import OCP
from sailnav.control.settings import NMPCSettings, parse_nmpc_settings
from sailnav.errors import ConfigError
from sailnav.model.yacht import YachtModel
from sailnav.wind.estimator import RollingWindEstimator

__all__ = ["MultistageNMPC", "TreeStatistics"]


@dataclass(frozen=True)
class TreeStatistics:
    """The wind statistics a step's branches are drawn from.

    Attributes
    ----------
    drift
        Direction drift ``a``, rad/s.
    sigma
        Direction volatility, rad/sqrt(s).
    speed_std
        Standard deviation of the speed offset, m/s.
    source
        ``"scenario"``, ``"online"``, ``"prior (scenario)"`` or ``"prior (zero)"``.
    """

    drift: float = 0.0
    sigma: float = 0.0
    speed_std: float = 0.0
    source: str = "scenario"


def _tree_shift(tree: MultistageOCP) -> tuple[np.ndarray, np.ndarray]:
    """Index maps ``new <- old`` shifting every branch of a tree solution by one stage.

    Branch ``b``'s variables and rows shift as the base problem's (``OCP.shift_w``,
    ``shift_g``) within the branch; the non-anticipativity rows of stage ``k`` take those of
    stage ``k + 1`` (the last shared stage keeps its own); the epigraph keeps its own.
    """
    base = tree.base
    shift_w = np.arange(tree.n_w)
    shift_g = np.arange(tree.n_g)
    for b in range(tree.m):
        shift_w[tree.w_index[b]] = tree.w_index[b][base.shift_w]
        shift_g[tree.g_index[b]] = tree.g_index[b][base.shift_g]
    if tree.na_rows.size:
        na = tree.na_rows.reshape(tree.robust_horizon, -1)
        for k in range(tree.robust_horizon - 1):
            shift_g[na[k]] = na[k + 1]
    return shift_w, shift_g


class MultistageNMPC(NMPC):
    """Scenario-tree NMPC under wind uncertainty, with the NMPC's interface.

    Parameters
    ----------
    model
        The yacht model (the prediction uses its smooth variant unless
        ``prediction_model`` is given).
    settings
        :class:`~sailnav.control.settings.NMPCSettings` (or a mapping): horizon, weights,
        solver, controllability rows of every branch.
    multistage
        :class:`~sailnav.control.multistage_settings.MultistageSettings` (or a mapping).
    margin_fn, prediction_model
        As for :class:`~sailnav.control.nmpc.NMPC`.

    Attributes
    ----------
    multistage
        The tree's settings.
    estimator
        The online estimator (``statistics = "online"``), else ``None``.
    central
        The branch whose plan is replayed by the fallback and reported as the prediction.
    """

    solver_name = "multistage"

    continue_chunk_default = 2
    """The tree's continuation runs in calls of 2 iterations and stops at the first applied
    iterate (``nmpc.continue_chunk``): an iteration of the tree costs M times the single
    problem's, and one call of 6 set its slowest steps (``docs/tuning.md``)."""

    regularised_cold = True
    """From a roll-out guess, sqpmethod's eigen-clip convexification of the tree has been seen
    to abort the first iteration without a return status (the comparison case at t = 0,
    M = 3, with every QP solver); the same cold solve regularised instead runs. It is the
    cold solve's second attempt only: as the first it fails far more often (sigma10 cell,
    M = 1: 24 fallbacks in 90 s against 0 with eigen-clip)."""

    def __init__(self, model: YachtModel, settings: NMPCSettings | dict | None = None,
                 multistage: MultistageSettings | dict | None = None,
                 margin_fn: ca.Function | None = None,
                 prediction_model: YachtModel | None = None):
        settings = parse_nmpc_settings(settings)
        c = settings.constraints
        if c is not None and c.turn_choice != "schedule":
            raise ConfigError(f"controller.nmpc.constraints.turn_choice = {c.turn_choice!r} "
                              "is not available for kind = 'multistage' (its branches share "
                              "one sign schedule); allowed: 'schedule'",
                              key="controller.nmpc.constraints.turn_choice")
        self.multistage = parse_multistage_settings(multistage)
        ms = self.multistage
        ms.check_horizon(settings.horizon)
        # The weights do not depend on the statistics: one build serves every (a, sigma).
        self._template = self._make_branches(TreeStatistics(), settings)
        self.central = int(np.argmax(self._template.weights))
        self.estimator = (RollingWindEstimator(settings.dt, ms.window)
                          if ms.statistics == "online" else None)
        self._scenario_stats = TreeStatistics()
        super().__init__(model, settings, margin_fn, prediction_model)
        self._shift_w, self._shift_g = _tree_shift(self.ocp)
        base = self.ocp.base
        # Every branch's cost in one call of the base cost, expanded and mapped over the
        # branches (a call of the base problem's MX Function per branch took ~10 times as
        # long).
        self._cost_map = ca.Function("branch_cost", [base.nlp["x"], base.nlp["p"]],
                                     [base.nlp["f"]]).expand().map(self.ocp.m)
        lay = base.p_layout
        self._p_rows = np.concatenate([
            np.r_[np.arange(lay["wind"].start),
                  self.ocp.p_layout["wind"].start + b * (lay["wind"].stop - lay["wind"].start)
                  + np.arange(lay["wind"].stop - lay["wind"].start),
                  self.ocp.p_layout["sign"].start + np.arange(self.ocp.n_p
                                                              - self.ocp.p_layout["sign"].start)]
            [:, None] for b in range(self.ocp.m)], axis=1)

    # ------------------------------------------------------------- the tree
    def _build_problem(self, margin_fn: ca.Function | None) -> MultistageOCP:
        ms = self.multistage
        return build_multistage_ocp(self.prediction_model, self.settings, margin_fn,
                                    self._template, robust_horizon=ms.robust_horizon,
                                    risk=ms.risk)

    def _make_branches(self, stats: TreeStatistics, settings: NMPCSettings | None = None
                       ) -> WindBranches:
        st = settings or self.settings
        ms = self.multistage
        tau = ms.tau_seconds(st.dt, st.horizon)
        d = direction_branches(stats.drift, stats.sigma, tau, ms.branches)
        s = speed_branches(stats.speed_std, ms.speed_branches) if ms.speed_branches > 1 \
            else None
        return wind_branches(d, s)

    @property
    def m(self) -> int:
        """Branches of the tree."""
        return self.ocp.m

    def use_wind_statistics(self, drift: float, sigma: float, speed_std: float = 0.0) -> None:
        """The scenario's wind statistics (what the planner is given), rad/s, rad/sqrt(s), m/s.

        Used by ``statistics = "scenario"``, and as the warm-up prior of ``"online"`` with
        ``prior = "scenario"``.
        """
        self._scenario_stats = TreeStatistics(float(drift), max(float(sigma), 0.0),
                                              max(float(speed_std), 0.0), "scenario")

    def _warmup_samples(self) -> int:
        ms = self.multistage
        span = ms.window if ms.warmup is None else min(ms.warmup, ms.window)
        return max(int(round(span / self.dt)) + 1, 3)

    def statistics(self) -> TreeStatistics:
        """The statistics the next step's branches use."""
        ms = self.multistage
        if self.estimator is None:
            return self._scenario_stats
        est = self.estimator
        if est.n_samples < self._warmup_samples():
            if ms.prior == "zero":
                return TreeStatistics(source="prior (zero)")
            return TreeStatistics(self._scenario_stats.drift, self._scenario_stats.sigma,
                                  self._scenario_stats.speed_std, "prior (scenario)")
        s = est.statistics()
        if ms.speed_std == "gusts":
            v_std = s.speed_std if np.isfinite(s.speed_std) else 0.0
        else:
            v_std = float(ms.speed_std)
        return TreeStatistics(s.drift, s.sigma, v_std, "online")

    # ---------------------------------------------------------------- state
    def reset(self) -> None:
        """Forget the warm start, the plan, the estimator's samples and the counters."""
        super().reset()
        self._branch_winds: np.ndarray | None = None
        self._branches: WindBranches | None = None
        self._stats_used = TreeStatistics()
        self._p: np.ndarray | None = None
        if self.estimator is not None:
            self.estimator.reset()

    @property
    def wants_forecast(self) -> bool:
        """Never: the branches are built from the measured wind and the statistics."""
        return False

    # ------------------------------------------------------- NMPC's hooks
    def _wind(self, wind: np.ndarray, forecast: np.ndarray | None) -> np.ndarray:
        """Every branch's wind over the horizon (kept); returns their weighted mean.

        The mean is what the sign schedule sees (one schedule for every branch).
        """
        w = np.asarray(wind, dtype=float).ravel()
        stats = self.statistics()
        br = self._make_branches(stats)
        winds = br.winds(float(w[0]), float(w[1]), self.dt, self.settings.horizon)
        self._branches, self._branch_winds, self._stats_used = br, winds, stats
        return np.tensordot(br.weights, winds, axes=1)

    def _parameters(self, z0: np.ndarray, ref: np.ndarray, wind_h: np.ndarray,
                    sign: np.ndarray, gate: np.ndarray) -> np.ndarray:
        self._p = self.ocp.parameters(z0, ref, self._branch_winds, sign, gate)
        return self._p

    def _warm_start(self, z0: np.ndarray, wind_h: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        tree = self.ocp
        winds = self._branch_winds
        n = self.settings.horizon
        if self._w is None:
            w0 = tree.lift([self._initial_guess(z0, winds[b], tree.base)
                            for b in range(tree.m)])
            if tree.epigraph is not None and self._p is not None:
                w0[tree.epigraph] = float(tree.branch_costs(w0, self._p).max())
            return w0, *self._initial_multipliers()
        w0 = self._w[self._shift_w]
        lam_x0 = self._lam_x[self._shift_w]
        lam_g0 = self._lam_g[self._shift_g]
        for b in range(tree.m):
            zi, ui = tree.z_idx[b], tree.u_idx[b]
            w0[zi[0]] = z0
            w0[zi[n]] = np.asarray(self._phi1(w0[zi[n - 1]], w0[ui[n - 1]],
                                              winds[b][-1])).ravel()
        return w0, lam_x0, lam_g0

    def _soft_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """None: the tree's cold start keeps its slacks at 0."""
        return np.arange(0), np.arange(0)

    def _initial_multipliers(self) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(self.ocp.n_w), self.ocp.initial_multipliers()

    def _plan_view(self, w: np.ndarray, wind_h: np.ndarray
                   ) -> tuple[OCP, np.ndarray, np.ndarray]:
        c = self.central
        return self.ocp.base, self.ocp.branch_primal(w, c), self._branch_winds[c]

    def _adopt(self, res: SolveResult, info: StepInfo, sign: np.ndarray, gate: np.ndarray,
               wind_h: np.ndarray) -> np.ndarray:
        u = super()._adopt(res, info, sign, gate, wind_h)
        tree = self.ocp
        base = tree.base
        w = res.w
        first = tree.first_inputs(w)
        info.extra["branch_first_inputs"] = first
        info.extra["non_anticipativity"] = float(np.abs(first - first[0]).max())
        info.extra["branch_plan_u"] = np.stack([[w[i] for i in tree.u_idx[b]]
                                                for b in range(tree.m)])
        info.extra["terminal_slack"] = float(max(
            w[tree.w_index[b][base.terminal_slack]].max(initial=0.0) for b in range(tree.m)))
        if base.n_margins:
            active = gate.T > 0.0
            worst = 0.0
            for b in range(tree.m):
                slacks = np.array([w[tree.w_index[b][s]] for s in base.margin_slack])
                worst = max(worst, float(slacks[active].max(initial=0.0)))
            info.max_slack = max(worst, 0.0) + res.shortfall
        if self.multistage.branch_costs and self._p is not None:
            costs = self.branch_costs(w, self._p)
            info.extra["branch_costs"] = costs
            if tree.epigraph is not None:
                # The epigraph rows are soft for the acceptance test (an iterate whose bound t
                # is still below the worst branch is applied: its inputs meet every hard row).
                info.extra["epigraph_shortfall"] = max(float(costs.max() - w[tree.epigraph]),
                                                       0.0)
        return u

    def branch_costs(self, w: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Every branch's cost at the tree primal ``w`` and parameters ``p``, (M,)."""
        tree = self.ocp
        return np.asarray(self._cost_map(w[tree.w_index.T], p[self._p_rows])).ravel()

    # ----------------------------------------------------------------- step
    def step(self, x: np.ndarray, t: float, reference: ReferenceWindow | np.ndarray,
             wind: np.ndarray, wind_forecast: np.ndarray | None = None
             ) -> tuple[np.ndarray, StepInfo]:
        """As :meth:`NMPC.step`, with the branches reported in ``info.extra``.

        ``info.extra`` adds ``branch_winds`` (M, N, 2), ``branch_weights``,
        ``wind_statistics`` (:class:`TreeStatistics`) and, for an applied solution,
        ``branch_first_inputs`` (M, 2), ``non_anticipativity`` (their largest difference),
        ``branch_plan_u`` (M, N, 2) and ``branch_costs`` (M,). ``wind_forecast`` is not
        used (:attr:`wants_forecast` is ``False``).
        """
        if self.estimator is not None:
            w = np.asarray(wind, dtype=float).ravel()
            if w.size == 2 and np.all(np.isfinite(w)):
                self.estimator.push(float(w[1]), float(w[0]))
        self._branch_winds = None
        u, info = super().step(x, t, reference, wind, wind_forecast)
        extra: dict[str, Any] = info.extra
        extra["branch_weights"] = self.ocp.weights
        extra["wind_statistics"] = self._stats_used
        if self._branch_winds is not None:
            extra["branch_winds"] = self._branch_winds
        return u, info
