"""The controllability constraints of the NMPC, from the analysis' margins.

Maps :class:`~sailnav.control.settings.ConstraintSettings` onto
:class:`sailnav.analysis.margins.Margins` built on the NMPC's prediction model, so the
constraints are the same expressions the analysis derives and the monitor evaluates.
"""

from __future__ import annotations

import casadi as ca

from sailnav.analysis.margins import Margins, MarginSettings
from sailnav.control.settings import ConstraintSettings
from sailnav.model.yacht import YachtModel

__all__ = ["controllability_margins", "enabled_families", "margin_settings",
           "surge_attainable"]

_FORM = {"sign_locked": "signed", "squared": "squared", "abs": "abs"}
_SURGE = {"applied": "default", "available": "available"}


def enabled_families(c: ConstraintSettings) -> tuple[str, ...]:
    """The families switched on, in the analysis' order."""
    return tuple(f for f in ("sway", "yaw_rate", "roll", "surge") if getattr(c, f))


def margin_settings(c: ConstraintSettings) -> MarginSettings:
    """The analysis' margin parameters for constraint settings ``c``."""
    form = _FORM[c.form]
    return MarginSettings(eps_v=c.eps_v, eps_r=c.eps_r, sway_form=form, yaw_form=form,
                          resistance=c.resistance, scales=dict(c.scales),
                          surge_form=_SURGE[c.surge_form], n_sheets=c.surge_sheets)


def controllability_margins(model: YachtModel, c: ConstraintSettings) -> ca.Function:
    """``g(x, u, w, sign) -> margins`` (normalised, >= 0 wanted) of the enabled families.

    Each row is divided by its family's scale (``eps_v``, ``eps_r``, 1 m/s, 100 N unless
    ``c.scales`` overrides them) so that one slack penalty weighs the families alike: a
    normalised violation of 1 is the loss of one whole margin at one stage.
    """
    margins = Margins(model, margin_settings(c))
    return margins.all_function(enabled_families(c), normalized=True, sign_input=True)


def surge_attainable(model: YachtModel, c: ConstraintSettings) -> ca.Function:
    """``(x, u, w) -> m``: the thrust at the best sheet less the resistance (N).

    The ``available`` surge form (:meth:`sailnav.analysis.margins.Margins.available_thrust`)
    unnormalised, over ``c.surge_sheets`` sheets: ``m < 0`` where no sheet gives the boat
    surge authority (the gate of ``surge_gate = "attainable"``). Only the rudder of ``u``
    enters.
    """
    settings = margin_settings(c.model_copy(update={"surge_form": "available"}))
    return Margins(model, settings).function("surge")
