"""Plain against buffered CasADi calls: the per-step functions of the closed loop.

Every function the loop calls at each control step, on the same arguments, through a plain
``casadi.Function`` call (NumPy arguments converted to ``DM``, results back) and through
:class:`sailnav.control.buffered.BufferedFunction` (arrays bound in place); the NMPC's
``nlpsol`` through a plain call and :class:`~sailnav.control.buffered.BufferedSolver`, on
one captured warm-started step of the beam leg. Both give the same numbers bit for bit
(``tests/test_buffered.py``); this prints what the conversion costs.

    python benchmarks/bench_buffered.py [--repeat N]
"""

import argparse
import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
from _timing import load_text

from sailnav.control.buffered import BufferedFunction, BufferedSolver
from sailnav.control.nmpc import NMPC
from sailnav.control.ocp import stage_dynamics
from sailnav.model.yacht import YachtModel
from sailnav.sensing.ekf import prediction_function

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from nmpc_helpers import beam_leg  # noqa: E402


def _per_call(fn, repeat: int) -> float:
    """Median over 5 batches of the time of one call (us)."""
    fn()
    batches = []
    for _ in range(5):
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn()
        batches.append((time.perf_counter() - t0) / repeat)
    return float(np.median(batches)) * 1e6


def _functions(model: YachtModel, ctrl: NMPC) -> list[tuple[str, ca.Function, tuple]]:
    x = np.array([0.0, 0.0, 0.1, 0.5, 3.0, 0.1, 0.0, 0.01])
    u = np.array([0.05, 0.4])
    w = np.array([4.0, np.pi])
    n_sub = 4
    interval = model.rk4.mapaccum("yacht_interval", n_sub)
    x_up = stage_dynamics(ctrl.prediction_model, ctrl.dt, ctrl.settings.rk4_steps)
    e = model.expr
    apparent = ca.Function("apparent_wind", [model.x, model.w],
                           [ca.vertcat(e["aw_speed"], e["aw_angle"])])
    n = ctrl.horizon + 1
    margins = ctrl.margin_fn.map(n)
    return [
        ("plant interval (4 RK4 sub-steps)", interval,
         (x, np.tile(model.pad_inputs(u)[:, None], (1, n_sub)),
          np.tile(w[:, None], (1, 3 * n_sub)), np.zeros((4, 3 * n_sub)), 0.05)),
        ("EKF prediction and Jacobian (compiled)", prediction_function(model, 0.2), (x, u, w)),
        ("apparent wind", apparent, (x, w)),
        ("warm start's last stage", x_up, (np.r_[x, u], u, w)),
        (f"margins along the plan ({n} stages)", margins,
         (np.tile(x[:, None], (1, n)), np.tile(u[:, None], (1, n)),
          np.tile(w[:, None], (1, n)), np.ones((2, n)))),
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2000, help="calls per timed batch")
    args = ap.parse_args()
    model = YachtModel()
    ctrl = NMPC(model, {"constraints": {}, "jit": True})
    print(f"== per-step functions, plain call against buffered ({load_text()})")
    print(f"  {'function':44s} {'plain':>9s} {'buffered':>9s} {'saved':>8s}")
    for name, fn, args_ in _functions(model, ctrl):
        bf = BufferedFunction(fn)
        plain = _per_call(lambda fn=fn, a=args_: fn(*a), args.repeat)
        buf = _per_call(lambda bf=bf, a=args_: bf(*a), args.repeat)
        print(f"  {name:44s} {plain:7.1f} us {buf:7.1f} us {plain - buf:6.1f} us")

    # One warm-started step of the beam leg, captured, then solved again and again.
    leg = beam_leg(offset=0.5)
    ctrl.set_previous_input(leg.u0)
    captured = {}
    warm = ctrl.solver

    class Capture:
        def __call__(self, **kw):
            captured.clear()
            captured.update({k: np.array(v, copy=True) for k, v in kw.items()})
            return warm(**kw)

        def stats(self):
            return warm.stats()

    ctrl.solver = Capture()
    for k in range(5):
        ctrl.step(leg.x0, 0.2 * k, leg.reference, leg.wind)
    plain_solver = warm.solver
    buffered = BufferedSolver(plain_solver)
    reps = max(1, args.repeat // 10)
    plain = _per_call(lambda: (plain_solver(**captured), plain_solver.stats()), reps)
    buf = _per_call(lambda: (buffered(**captured), buffered.stats()), reps)
    print(f"  {'NMPC solve and its stats (warm, aware)':44s} {plain:7.1f} us {buf:7.1f} us "
          f"{plain - buf:6.1f} us")


if __name__ == "__main__":
    main()
