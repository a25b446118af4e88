"""Multi-stage NMPC settings: validated data (a scenario file's ``[controller.multistage]``).

The tree's shape (branches, robust horizon, risk measure), the spread of its winds (``tau``,
the speed branches) and where the wind statistics come from (``statistics``: the scenario's,
or estimated online from the measured wind). Everything else (horizon, weights, solver,
controllability rows) is the NMPC's own :class:`~sailnav.control.settings.NMPCSettings`.
The reasons for the defaults are in ``docs/multistage.md``.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from sailnav.control.branches import MAX_BRANCHES
from sailnav.control.settings import parse_table
from sailnav.errors import ConfigError
from sailnav.schema import Strict

__all__ = ["MAX_TREE_BRANCHES", "MultistageSettings", "parse_multistage_settings"]

MAX_TREE_BRANCHES = 27
"""Most branches of the product tree (direction x speed): the NLP grows linearly with them."""


class MultistageSettings(Strict):
    """The scenario tree of :class:`~sailnav.control.multistage.MultistageNMPC`.

    Parameters
    ----------
    branches
        Direction branches M (Gauss-Hermite nodes of the direction increment), 1 to 9.
    robust_horizon
        Inputs shared by every branch (non-anticipativity), 1 to the NMPC's horizon.
    risk
        ``"mean"``: the branches' weighted mean cost; ``"worst"``: the worst branch.
    tau
        Duration (s) over which the branches spread (the increment ``N(a tau, sigma^2 tau)``):
        ``"horizon"`` (``N dt``, default: the direction's spread at the end of the
        horizon), ``"robust"`` (``robust_horizon dt``, the textbook tree) or seconds.
    statistics
        Where drift ``a``, volatility ``sigma`` and the speed spread come from:
        ``"online"`` (default: a :class:`~sailnav.wind.estimator.RollingWindEstimator` fed
        the measured wind every step) or ``"scenario"`` (what the planner is given: the
        planner's ``drift``/``volatility``, by default the scenario wind's).
    window
        ``"online"``: the estimator's window, s.
    warmup
        ``"online"``: seconds of measurements before the estimates replace ``prior``;
        ``None``: a full window.
    prior
        ``"online"``: the statistics used during the warm-up: ``"zero"`` (default: no
        drift, no volatility, no speed spread; the deterministic controller's held wind in
        every branch) or ``"scenario"`` (as with ``statistics = "scenario"``).
    speed_branches
        Speed branches per direction branch (1: none; the tree then has
        ``branches x speed_branches`` branches, at most :data:`MAX_TREE_BRANCHES`).
    speed_std
        Standard deviation of the speed offset: ``"gusts"`` (the scenario's gust intensity
        times its mean speed; online: the estimated speed spread) or m/s.
    aware
        The controllability rows (``controller.nmpc.constraints``, defaults as for the
        ``aware`` kind) in every branch; ``False``: none (the baseline's tree).
    branch_costs
        Report each branch's cost in ``info.extra`` (one evaluation of the base problem per
        branch after the solve).
    """

    branches: Annotated[int, Field(strict=True, ge=1, le=MAX_BRANCHES)] = 3
    robust_horizon: Annotated[int, Field(strict=True, ge=1, le=50)] = 1
    risk: Literal["mean", "worst"] = "mean"
    tau: Literal["horizon", "robust"] | Annotated[float, Field(gt=0.0, le=600.0,
                                                               allow_inf_nan=False)] = "horizon"
    statistics: Literal["scenario", "online"] = "online"
    window: Annotated[float, Field(gt=0.0, le=3600.0, allow_inf_nan=False)] = 30.0
    warmup: Annotated[float, Field(ge=0.0, le=3600.0, allow_inf_nan=False)] | None = None
    prior: Literal["scenario", "zero"] = "zero"
    speed_branches: Annotated[int, Field(strict=True, ge=1, le=MAX_BRANCHES)] = 1
    speed_std: Literal["gusts"] | Annotated[float, Field(ge=0.0, le=20.0,
                                                         allow_inf_nan=False)] = "gusts"
    aware: bool = True
    branch_costs: bool = True

    @model_validator(mode="after")
    def _tree_size(self) -> MultistageSettings:
        m = self.branches * self.speed_branches
        if m > MAX_TREE_BRANCHES:
            raise ValueError(f"branches x speed_branches = {m}; at most {MAX_TREE_BRANCHES}")
        return self

    @property
    def m(self) -> int:
        """Branches of the tree (direction x speed)."""
        return self.branches * self.speed_branches

    def tau_seconds(self, dt: float, horizon: int) -> float:
        """``tau`` in seconds for a sampling time ``dt`` and a horizon of ``horizon`` steps."""
        if self.tau == "horizon":
            return dt * horizon
        if self.tau == "robust":
            return dt * self.robust_horizon
        return float(self.tau)

    def check_horizon(self, horizon: int, source: str = "<settings>") -> None:
        """Raise a :class:`ConfigError` when ``robust_horizon`` exceeds ``horizon``."""
        if self.robust_horizon > horizon:
            raise ConfigError(f"{source}: key 'multistage.robust_horizon' = "
                              f"{self.robust_horizon} is not allowed; allowed range: 1 to the "
                              f"NMPC's horizon ({horizon})", source=source,
                              key="multistage.robust_horizon")


def parse_multistage_settings(data: dict | MultistageSettings | None,
                              source: str = "<settings>") -> MultistageSettings:
    """Validate a mapping (e.g. a TOML table) into :class:`MultistageSettings`.

    Raises
    ------
    ConfigError
        Naming ``source``, the key and what is allowed.
    """
    return parse_table(MultistageSettings, data, source, "multistage settings")
