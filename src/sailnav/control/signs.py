"""The sign schedule of the sign-locked constraints and the gating of the margin rows.

The sign-locked form writes ``|v| >= eps_v`` and ``|r| >= eps_r`` as ``s_k v_k >= eps_v`` and
``s_k r_k >= eps_r`` with a sign ``s_k`` per stage chosen outside the solver (convex in the
state). :class:`SignSchedule` chooses those signs at every step and says which margin rows
are on at each stage:

- ``sign_rule = "measured"``: the measured sign with hysteresis (it changes only when the
  measured value has the other sign by more than the margin), the same at every stage.
- ``sign_rule = "receding"``: a schedule over the stages that recedes with the horizon. Each
  step shifts it one stage; the newest stage takes the sign the reference asks for
  (:meth:`SignSchedule.end_signs`): the turn towards the reference's look-ahead point
  (:meth:`SignSchedule.lookahead`) for ``r``, the reference's tack for ``v``. A stage whose
  previous prediction is clearly on the other side adopts that side, and stage 0 (the
  measurement) keeps the side it is clearly on.
- Gates (:meth:`SignSchedule.gates`): at stage 0 the families that depend on the state only
  are off (the state is the measurement); where the schedule changes sign, the row of the
  first stage with the new sign is off (the reversal gets two intervals); with
  ``during_tack = "suspend"`` every row is off within ``tack_pad`` seconds of a planned
  switch of the reference.

See :class:`~sailnav.control.settings.ConstraintSettings` for the settings.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from sailnav.control.settings import ConstraintSettings

__all__ = ["SignSchedule"]

_SIGNED = ("sway", "yaw_rate")
"""The sign-locked families, in the order of the sign vector ``[s_v, s_r]``."""


class SignSchedule:
    """Signs ``[s_v, s_r]`` of the sign-locked rows at stages 0..N, and the row gates.

    Parameters
    ----------
    constraints
        The constraint settings (``None``: the baseline, every sign ``+1``).
    horizon
        Number of shooting intervals N.
    dt
        Sampling time (s) of the stages.
    families
        The constraint families of a stage's margin rows, in row order (empty for a
        user-supplied margin function: no row is then state-only or sign-locked).
    n_margins
        Number of margin rows per stage.

    Attributes
    ----------
    measured
        The measured signs with hysteresis (``sign_rule = "measured"``).
    end
        The signs the reference asked for at the last stage, at the last step.
    current
        The receding schedule, (2, N + 1), or ``None`` before the first step.
    """

    def __init__(self, constraints: ConstraintSettings | None, horizon: int, dt: float,
                 families: Sequence[str] = (), n_margins: int = 0):
        self.settings = constraints
        self.horizon = int(horizon)
        self.times = dt * np.arange(self.horizon + 1)
        """Offsets (s) of the N + 1 stages from the current time."""
        self.n_margins = int(n_margins)
        locked = constraints is not None and constraints.form == "sign_locked"
        self.state_rows = [i for i, f in enumerate(families) if f != "surge"]
        """Rows of the families that depend on the state only (off at stage 0)."""
        self.sign_rows = ({i: _SIGNED.index(f) for i, f in enumerate(families)
                           if f in _SIGNED} if locked else {})
        """Sign-locked rows: row index -> index in ``[s_v, s_r]``."""
        self.reset()

    @property
    def locked(self) -> bool:
        """Whether the rows are sign-locked (``form = "sign_locked"``)."""
        return self.settings is not None and self.settings.form == "sign_locked"

    @property
    def receding(self) -> bool:
        """Whether the signs follow the receding rule (and need a look-ahead point)."""
        return self.locked and self.settings.sign_rule == "receding"

    def reset(self) -> None:
        """Forget the schedule, the measured signs and a held turn."""
        self.measured = np.ones(2)
        self.end = np.ones(2)
        self.current: np.ndarray | None = None
        self._held_turn: tuple[float, int] | None = None

    def adopt(self, schedule: np.ndarray, hold_steps: int = 0) -> None:
        """Make ``schedule`` (2, N + 1) the current one (a controller's choice of the signs).

        ``hold_steps``: for that many of the next steps the newest stage's yaw-rate sign is
        the schedule's last one, whatever the reference asks (so the choice is not undone
        as soon as it is made).
        """
        self.current = np.array(schedule, dtype=float)
        self._held_turn = (float(schedule[1, -1]), int(hold_steps)) if hold_steps > 0 \
            else None

    # ------------------------------------------------------------------ signs
    def signs(self, x: np.ndarray, ref: np.ndarray, wind: np.ndarray,
              target: np.ndarray | None = None, pred: np.ndarray | None = None
              ) -> np.ndarray:
        """The signs at stages 0..N, (2, N + 1); advances the schedule by one step.

        Parameters
        ----------
        x
            Measured state (8).
        ref
            Reference over the horizon, (N + 1, 4).
        wind
            Wind over the horizon, (N, 2).
        target
            The reference's look-ahead point (:meth:`lookahead`); default: its last point.
        pred
            The previous plan's predicted states (N + 1, 8), ``None`` without a plan.
        """
        c = self.settings
        n = self.horizon
        if not self.locked:
            return np.ones((2, n + 1))
        eps = np.array([c.eps_v, c.eps_r])
        meas = np.array([x[5], x[7]])
        if c.sign_rule == "measured":
            flip = (np.sign(meas) * self.measured < 0) & (np.abs(meas) > eps)
            self.measured = np.where(flip, -self.measured, self.measured)
            return np.tile(self.measured[:, None], (1, n + 1))
        if target is None:
            target = ref[-1, :2]
        self.end = self.end_signs(x, ref, wind, target, pred)
        if self._held_turn is not None:
            value, left = self._held_turn
            self.end[1] = value
            self._held_turn = (value, left - 1) if left > 1 else None
        if self.current is None:
            sched = np.tile(np.where(np.abs(meas) > eps, np.sign(meas),
                                     self.end)[:, None], (1, n + 1))
            sched[:, -1] = self.end
        else:
            sched = np.column_stack([self.current[:, 1:], self.end])
            if pred is not None:
                # A stage whose previous prediction is clearly on the other side (it paid
                # slack to get there) adopts that side; not a stage whose row was off.
                vals = pred[1:n + 1][:, [5, 7]].T
                was_on = self.current[:, 1:] == self.current[:, :-1]
                flip = ((np.sign(vals) * sched[:, :-1] < 0) & (np.abs(vals) > eps[:, None])
                        & was_on)
                sched[:, :-1] = np.where(flip, -sched[:, :-1], sched[:, :-1])
        # Stage 0 is the measurement: it keeps the side it is clearly on.
        flip0 = (np.sign(meas) * sched[:, 0] < 0) & (np.abs(meas) > eps)
        sched[:, 0] = np.where(flip0, -sched[:, 0], sched[:, 0])
        self.current = sched
        return sched.copy()

    def end_signs(self, x: np.ndarray, ref: np.ndarray, wind: np.ndarray,
                  target: np.ndarray, pred: np.ndarray | None = None) -> np.ndarray:
        """Signs the reference asks for at the last stage (with the dead band).

        Sway: the leeway side of the reference's tack at the last node, or the windward side
        when the turn towards ``target`` bears away by more than ``sway_turn_deg``. Yaw
        rate: the turn towards ``target`` (the reference one look-ahead time beyond the
        horizon) seen from the predicted last state of the previous plan ``pred`` (the
        state ``x`` without a plan), the shorter way unless ``gybe_turn_deg`` sends a large
        turn round through the wind astern. Inside the dead band a sign keeps its last
        value.
        """
        c = self.settings
        band = np.deg2rad(c.sign_band_deg)
        out = self.end.copy()
        wind_from = wind[-1, 1] - np.pi
        side = np.sin(ref[-1, 2] - wind_from)
        if abs(side) > np.sin(band):
            out[0] = np.sign(side)
        xe = pred[-1] if pred is not None else x
        cphi = np.cos(xe[2])
        xd = xe[4] * np.cos(xe[3]) - xe[5] * np.sin(xe[3]) * cphi
        yd = xe[4] * np.sin(xe[3]) + xe[5] * np.cos(xe[3]) * cphi
        course = np.arctan2(yd, xd) if np.hypot(xd, yd) > 1e-6 else xe[3]
        bearing = np.arctan2(target[1] - xe[1], target[0] - xe[0])
        sigma = float(np.angle(np.exp(1j * (bearing - course))))
        if c.gybe_turn_deg is not None and abs(sigma) > np.deg2rad(c.gybe_turn_deg):
            # The shorter way passes head to wind when the wind's bearing lies within it.
            head = float(np.angle(np.exp(1j * (wind_from - course))))
            if np.sign(head) == np.sign(sigma) and abs(head) < abs(sigma):
                sigma -= 2 * np.pi * np.sign(sigma)
        if abs(sigma) > band:
            out[1] = np.sign(sigma)
        # Bearing away (turning away from the wind) sideslips the hull to windward: a
        # leeward sign would forbid the turn.
        if c.sway_turn_deg is not None and abs(sigma) > np.deg2rad(c.sway_turn_deg) \
                and np.sign(sigma) == np.sign(side):
            out[0] = -np.sign(sigma)
        return out

    def lookahead(self, reference: object, t: float, ref: np.ndarray) -> np.ndarray | None:
        """Reference position ``sign_lookahead`` seconds after the end of the horizon.

        ``reference`` is what the step was given (a window with ``sample``, a callable of
        times, or the array ``ref``: then the point is extrapolated along its last heading
        at its last speed). ``None`` unless the receding rule is in use.
        """
        if not self.receding:
            return None
        c = self.settings
        t_far = t + self.times[-1] + c.sign_lookahead
        if hasattr(reference, "sample"):
            return np.asarray(reference.sample([t_far]), dtype=float).reshape(-1)[:2]
        if callable(reference):
            return np.asarray(reference(np.array([t_far])), dtype=float).reshape(-1)[:2]
        d = ref[-1, 3] * c.sign_lookahead
        return ref[-1, :2] + d * np.array([np.cos(ref[-1, 2]), np.sin(ref[-1, 2])])

    # ------------------------------------------------------------------ gates
    def gates(self, signs: np.ndarray, reference: object = None,
              t: float = 0.0) -> tuple[np.ndarray, bool]:
        """Which margin rows are on at each stage, and whether a planned tack suspends any.

        Parameters
        ----------
        signs
            The step's signs, (2, N + 1).
        reference
            The step's reference; one with ``switching_near`` (a
            :class:`~sailnav.control.base.ReferenceWindow`) marks its planned switches.
        t
            Time (s) of stage 0.

        Returns
        -------
        gate, suspended
            (n_margins, N + 1) of 0/1, and whether any stage lies within ``tack_pad`` of a
            planned switch (``during_tack = "suspend"``: its rows are off).
        """
        n = self.horizon
        gate = np.ones((self.n_margins, n + 1))
        if self.n_margins:
            gate[self.state_rows, 0] = 0.0
            for i, j in self.sign_rows.items():
                gate[i, np.nonzero(signs[j, 1:] != signs[j, :-1])[0] + 1] = 0.0
        c = self.settings
        if c is None or c.during_tack != "suspend" or not hasattr(reference, "switching_near"):
            return gate, False
        tacking = reference.switching_near(t + self.times, c.tack_pad)
        gate[:, tacking] = 0.0
        return gate, bool(tacking.any())
