"""The boat's sensors and estimator as the closed loop calls them, once per control step.

>>> sensors = Sensors(spec, plant_model, rng, dt_control)      # doctest: +SKIP
>>> sensors.reset()                                             # doctest: +SKIP
>>> obs = sensors.observe(t, x_true, u_applied, w_true)         # doctest: +SKIP
>>> controller.step(obs.x_est, t, reference, obs.wind_est)      # doctest: +SKIP

Measurement models (``z`` a standard normal, one per channel and step)
    GNSS ``[x, y] + e``, ``e`` a first-order Gauss-Markov error per axis (sd ``gnss.sd``,
    correlation time ``gnss.correlation_time``; white if 0), started stationary; attitude
    ``[phi + sd z, psi + bias + sd z]``; gyro ``[p + sd z, r + sd z]``; speed
    ``[u + sd z, v + sd z]``; anemometer, on the model's apparent wind ``(S, a)`` at the
    sail's centre of effort (or at the masthead ``anemometer.height`` gives):
    ``max(0, S + bias + hypot(sd, fraction S) z)`` and ``a + bias + sd z``. Each channel is
    then sampled, held and delayed (:mod:`sailnav.sensing.channel`) and the estimator
    (:mod:`sailnav.sensing.estimator`, :mod:`sailnav.sensing.ekf`) turns the readings into
    the state and the true-wind estimate.

Randomness
    Only from the generator passed in. Unless the sensing is perfect, every step draws
    exactly 10 standard normals, in this order, whatever the rates, delays and noise levels:
    GNSS x, GNSS y, heading, heel, roll rate, yaw rate, surge, sway, apparent wind speed,
    apparent wind angle (a draw falling between two samples of its channel is discarded).
    Perfect sensing draws nothing.

Perfect sensing (:attr:`SensingSpec.is_perfect`)
    ``x_est`` and ``wind_est`` are copies of ``x_true`` and ``w_true``, bit for bit.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from sailnav.sensing.channel import Channel, Reading, Timing, steps, timing
from sailnav.sensing.ekf import ExtendedKalmanFilter
from sailnav.sensing.estimator import StateEstimator, WindFilter, gain
from sailnav.sensing.spec import SensingSpec
from sailnav.sensing.triangle import WindTriangle, at_sensor

__all__ = ["DRAWS_PER_STEP", "Observation", "Sensors"]

DRAWS_PER_STEP = 10
"""Standard normals drawn per control step by imperfect sensing."""

_CHANNELS = ("gnss", "attitude", "gyro", "speed", "anemometer")


@dataclass(frozen=True)
class Observation:
    """What the controller and the planner are handed at one control step.

    Attributes
    ----------
    t
        Time (s).
    x_est
        State estimate ``[x, y, phi, psi, u, v, p, r]`` (8,).
    wind_est
        True-wind estimate ``[V_tw, alpha_tw]`` (m/s, rad, direction blown TO) (2,).
    wind_apparent_measured
        The anemometer's reading ``[speed, angle]`` (m/s, rad, model convention) (2,).
    wind_apparent_true
        The model's apparent wind at the true state (2,), for the record.
    readings
        The held, delayed readings per channel: ``gnss [x, y]``, ``attitude [phi, psi]``,
        ``gyro [p, r]``, ``speed [u, v]``, ``anemometer [speed, angle]``.
    """

    t: float
    x_est: np.ndarray
    wind_est: np.ndarray
    wind_apparent_measured: np.ndarray
    wind_apparent_true: np.ndarray
    readings: dict[str, np.ndarray] = field(default_factory=dict)


class Sensors:
    """The instruments and the estimator of one run.

    Parameters
    ----------
    spec
        The ``[sensing]`` spec (resolved here against its preset).
    model
        The plant's :class:`~sailnav.model.yacht.YachtModel`: the anemometer reads its
        apparent wind.
    rng
        The sensor-noise generator (see the module notes for the draw order).
    dt_control
        The control interval (s); :meth:`observe` is called once per interval.
    estimator_model
        The model whose geometry and kinematics the estimator uses (the controller's
        nominal boat); default ``model``.
    """

    def __init__(self, spec: SensingSpec, model: object, rng: np.random.Generator,
                 dt_control: float, *, estimator_model: object | None = None):
        if not (dt_control > 0 and math.isfinite(dt_control)):
            raise ValueError(f"dt_control must be > 0, got {dt_control}")
        self.spec = spec.resolved()
        self.perfect = spec.is_perfect
        self.dt = float(dt_control)
        self.rng = rng
        s = self.spec
        height = s.anemometer.height
        self.plant_triangle = WindTriangle(at_sensor(model, height))
        est_model = model if estimator_model is None else estimator_model
        self.triangle = (self.plant_triangle if estimator_model is None
                         else WindTriangle(at_sensor(est_model, height)))
        self.timings: dict[str, Timing] = {
            name: timing(getattr(s, name).rate_hz, getattr(s, name).delay, self.dt)
            for name in _CHANNELS}
        self._channels = {name: Channel(tm) for name, tm in self.timings.items()}
        g = self.timings["gnss"]
        self.estimator = StateEstimator(est_model, self.dt,
                                        gain(g.period_s, s.estimator.position_time_constant),
                                        g.delay)
        self.ekf: ExtendedKalmanFilter | None = None
        if s.estimator.kind == "ekf":
            self.ekf = ExtendedKalmanFilter(est_model, self.dt, _variances(s),
                                            max(tm.delay for tm in self.timings.values()))
        self.wind_filter = WindFilter(steps(s.estimator.wind_window, self.dt),
                                      s.estimator.wind_filter)
        a = self.timings["anemometer"]
        self._history: deque[tuple[int, np.ndarray]] = deque(maxlen=a.delay + a.period + 1)
        tau = s.gnss.correlation_time
        self._gm = 0.0 if tau == 0.0 else math.exp(-g.period_s / tau)
        self.reset()

    def reset(self) -> None:
        """Forget every sample, filter state and the GNSS error (a new run)."""
        for ch in self._channels.values():
            ch.reset()
        self.estimator.reset()
        if self.ekf is not None:
            self.ekf.reset()
        self.wind_filter.reset()
        self._history.clear()
        self._k = 0
        self._gnss_error: np.ndarray | None = None
        self._wind_taken: int | None = None
        self._wind_vec = np.zeros(2)
        self._wind_est: np.ndarray | None = None

    # ---------------------------------------------------------------- measurement
    def _measure(self, k: int, x: np.ndarray, aw: np.ndarray) -> dict[str, np.ndarray]:
        """The raw measurements of step ``k`` (before sampling and delay); draws 10 normals."""
        s = self.spec
        z = self.rng.standard_normal(DRAWS_PER_STEP)
        if self._channels["gnss"].is_sample_step(k):
            white = s.gnss.sd * z[0:2]
            if self._gnss_error is None:
                self._gnss_error = white
            else:
                a = self._gm
                self._gnss_error = a * self._gnss_error + math.sqrt(1.0 - a * a) * white
        att, gyro, spd, an = s.attitude, s.gyro, s.speed, s.anemometer
        d2r = math.pi / 180.0
        speed_sd = math.hypot(an.speed_sd, an.speed_sd_fraction * aw[0])
        return {
            "gnss": x[0:2] + self._gnss_error,
            "attitude": np.array([x[2] + att.heel_sd_deg * d2r * z[3],
                                  x[3] + (att.heading_bias_deg + att.heading_sd_deg * z[2])
                                  * d2r]),
            "gyro": np.array([x[6] + gyro.roll_rate_sd_deg_s * d2r * z[4],
                              x[7] + gyro.yaw_rate_sd_deg_s * d2r * z[5]]),
            "speed": np.array([x[4] + spd.surge_sd * z[6], x[5] + spd.sway_sd * z[7]]),
            "anemometer": np.array([max(0.0, aw[0] + an.speed_bias + speed_sd * z[8]),
                                    aw[1] + (an.angle_bias_deg + an.angle_sd_deg * z[9])
                                    * d2r]),
        }

    # ------------------------------------------------------------------- the step
    def observe(self, t: float, x_true: np.ndarray, u_applied: np.ndarray,
                w_true: np.ndarray) -> Observation:
        """Measure the true state and wind at this control step and estimate.

        Parameters
        ----------
        t
            Time (s), recorded in the observation.
        x_true
            The plant's true state (8,).
        u_applied
            The inputs applied over the previous interval (from the previous control step
            to this one; zeros at the first step): the EKF's prediction uses them.
        w_true
            The true wind ``[V_tw, alpha_tw]`` at the boat.

        Returns
        -------
        Observation
            The state and true-wind estimates, the anemometer's reading and the readings.
        """
        x = np.array(x_true, dtype=float)
        w = np.array(w_true, dtype=float)
        aw_true = self.plant_triangle.apparent(x, w)
        if self.perfect:
            self._k += 1
            readings = {"gnss": x[0:2].copy(), "attitude": x[2:4].copy(),
                        "gyro": x[6:8].copy(), "speed": x[4:6].copy(),
                        "anemometer": aw_true.copy()}
            return Observation(float(t), x, w, aw_true.copy(), aw_true, readings)
        k = self._k
        self._k += 1
        raw = self._measure(k, x, aw_true)
        rd: dict[str, Reading] = {}
        for name, ch in self._channels.items():
            rd[name] = ch.update(k, raw[name] if ch.is_sample_step(k) else None)
        if self.ekf is None:
            x_est = self.estimator.update(k, rd["gnss"], rd["attitude"], rd["gyro"],
                                          rd["speed"])
        else:
            wind_prev = np.zeros(2) if self._wind_est is None else self._wind_est
            x_est = self.ekf.update(k, rd, np.asarray(u_applied, float), wind_prev)
        self._history.append((k, x_est))
        aw = rd["anemometer"]
        if aw.taken != self._wind_taken:
            x_then = next(xe for j, xe in self._history if j == aw.taken)
            self._wind_vec = self.triangle.true_wind_ned(x_then, aw.value)
            self._wind_taken = aw.taken
        wind_est = self.wind_filter.update(self._wind_vec)
        self._wind_est = wind_est
        return Observation(float(t), x_est.copy(), wind_est, aw.value.copy(), aw_true,
                           {name: r.value for name, r in rd.items()})


def _variances(s: SensingSpec) -> np.ndarray:
    """Measurement variance of each state ``[x, y, phi, psi, u, v, p, r]`` (SI units)."""
    d2r = math.pi / 180.0
    sd = np.array([s.gnss.sd, s.gnss.sd, s.attitude.heel_sd_deg * d2r,
                   s.attitude.heading_sd_deg * d2r, s.speed.surge_sd, s.speed.sway_sd,
                   s.gyro.roll_rate_sd_deg_s * d2r, s.gyro.yaw_rate_sd_deg_s * d2r])
    return sd**2
