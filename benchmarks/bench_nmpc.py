"""NMPC real-time benchmark: solve times, iterations, success and tracking per solver.

Targets (issue 5), for the default solver with the controllability constraints on, on the
comparison case: per-step solve time median <= 5 ms, p95 <= 15 ms, max < 200 ms (the
sampling time), >= 99 % of the solves successful.

Cases (constant 4 m/s wind unless stated; references from the model's own polar, at 97 %
of its speed, never faster):

- ``comparison``: the goal ~80 m upwind-ish: a close-hauled leg (50 deg off the wind, port
  tack) from the origin to the goal (80, 0) m, 45 s.
- ``comparison-stbd``: the same leg on starboard tack (the mirror image).
- ``beam``: a beam reach along a straight line, starting 2 m to leeward of it, 30 s.
- ``beam-slow``: the same at 90 % of the polar speed: the boat must shed speed, which the
  surge family (thrust >= resistance) forbids beyond the keel's drag, so the constraint is
  active at every stage (the hardest case for the solvers).
- ``noisy``: the comparison leg with a noisy wind measurement (0.1 m/s, 2 deg, seeded).
- ``shift``: the comparison leg while the wind backs by 20 deg over the run (the boat is
  freed from 50 to 70 deg off the wind).

Every configuration is run ``--repeats`` times (the machine is shared: the tables pool the
repeats; "best med" is the lowest median of one run). Solvers are compiled (``jit``) and
cached under ``$SAILNAV_CACHE`` (default ``~/.cache/sailnav``); the first run builds them.

Usage::

    python benchmarks/bench_nmpc.py [--repeats 3] [--quick] [--no-jit]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field

import numpy as np

from sailnav.control.base import ReferenceWindow
from sailnav.control.nmpc import NMPC
from sailnav.model.vpp import steady_state
from sailnav.model.yacht import YachtModel
from sailnav.sim.simulate import Plant

TWS = 4.0
SPEED_FRACTION = 0.97
GOAL = np.array([80.0, 0.0])


@dataclass
class Case:
    """One closed-loop benchmark case."""

    name: str
    reference: ReferenceWindow
    x0: np.ndarray
    u0: np.ndarray
    t_end: float
    wind: object  # t (n,) -> (n, 2) true wind
    noise: tuple[float, float] = (0.0, 0.0)  # measured wind: speed (m/s), direction (rad)
    info: dict = field(default_factory=dict)


def leg(model: YachtModel, name: str, twa_deg: float, course_deg: float, tack: int,
        t_end: float, offset: float = 0.0, shift_deg: float = 0.0,
        noise: tuple[float, float] = (0.0, 0.0), start: np.ndarray | None = None,
        fraction: float = SPEED_FRACTION) -> Case:
    """A straight leg at ``twa_deg`` off the wind on ``tack`` (+1 port, -1 starboard).

    The reference moves at ``fraction`` of the model's steady speed at that angle;
    the boat starts trimmed for it, ``offset`` m to leeward of the line.
    """
    st = steady_state(model, TWS, twa_deg)
    course = np.deg2rad(course_deg)
    wind_from = course - tack * np.deg2rad(twa_deg)
    heading = course - tack * st["leeway"]
    speed = fraction * st["speed"]
    origin = np.zeros(2) if start is None else np.asarray(start, dtype=float)
    t = np.arange(0.0, t_end + 10.0, 0.2)
    xy = origin[:, None] + speed * t * np.array([[np.cos(course)], [np.sin(course)]])
    ref = ReferenceWindow(t, np.column_stack([xy.T, np.full_like(t, heading),
                                              np.full_like(t, speed)]))
    normal = np.array([-np.sin(course), np.cos(course)])  # to starboard of the course
    pos = origin + tack * offset * normal  # leeward side
    x0 = np.array([pos[0], pos[1], tack * st["phi"], heading, st["u"], tack * st["v"], 0, 0])
    u0 = np.array([tack * st["delta_r"], st["sheet"]])
    to0 = wind_from + np.pi
    rate = -tack * np.deg2rad(shift_deg) / t_end  # backing for port tack frees the boat

    def wind(times: np.ndarray) -> np.ndarray:
        times = np.atleast_1d(np.asarray(times, dtype=float))
        return np.column_stack([np.full(times.size, TWS), to0 + rate * times])

    return Case(name, ref, x0, u0, t_end, wind, noise,
                {"twa_deg": twa_deg, "speed": speed, "polar_speed": st["speed"]})


def cases(model: YachtModel, quick: bool = False) -> list[Case]:
    """The benchmark cases (``quick``: the comparison case only)."""
    out = [leg(model, "comparison", 50.0, 0.0, +1, 45.0)]
    if quick:
        return out
    out += [leg(model, "comparison-stbd", 50.0, 0.0, -1, 45.0),
            leg(model, "beam", 90.0, 90.0, +1, 30.0, offset=2.0),
            leg(model, "beam-slow", 90.0, 90.0, +1, 30.0, offset=2.0, fraction=0.9),
            leg(model, "noisy", 50.0, 0.0, +1, 45.0, noise=(0.1, np.deg2rad(2.0))),
            leg(model, "shift", 50.0, 0.0, +1, 45.0, shift_deg=20.0)]
    return out


def run(ctrl: NMPC, model: YachtModel, case: Case, seed: int = 0) -> dict:
    """One closed loop; per-step records."""
    rng = np.random.default_rng(seed)
    plant = Plant(model, case.wind)
    ctrl.reset()
    ctrl.set_previous_input(case.u0)
    x, t = case.x0.copy(), 0.0
    rec = {k: [] for k in ("time", "iters", "ok", "err", "slack")}
    for _ in range(int(round(case.t_end / ctrl.dt))):
        w = case.wind(np.array([t]))[0] + np.array(case.noise) * rng.standard_normal(2)
        u, info = ctrl.step(x, t, case.reference, w)
        r = case.reference.sample([t])[0]
        rec["time"].append(info.solve_time)
        rec["iters"].append(info.iterations)
        rec["ok"].append(info.success)
        rec["err"].append(np.hypot(x[0] - r[0], x[1] - r[1]))
        rec["slack"].append(info.max_slack)
        x, status, _, t = plant.advance(x, u, t, ctrl.dt)
        if status is not None:
            break
    out = {k: np.asarray(v, dtype=float) for k, v in rec.items()}
    out["final_goal_distance"] = float(np.hypot(*(x[:2] - GOAL)))
    return out


def pooled(runs: list[dict]) -> dict:
    """Statistics over the steps of several runs."""
    t = np.concatenate([r["time"] for r in runs]) * 1e3
    it = np.concatenate([r["iters"] for r in runs])
    ok = np.concatenate([r["ok"] for r in runs])
    return {"min": t.min(), "med": np.median(t), "p95": np.percentile(t, 95), "max": t.max(),
            "best_med": min(np.median(r["time"]) * 1e3 for r in runs),
            "it_med": np.median(it), "it_max": it.max(), "ok": 100 * ok.mean(),
            "rmse": float(np.sqrt(np.mean(runs[0]["err"] ** 2))),
            "slack": max(r["slack"].max(initial=0.0) for r in runs)}


HEADER = (f"{'solver':<10} {'constr':<7} {'min':>6} {'med':>6} {'p95':>6} {'max':>7} "
          f"{'best med':>8} {'it med':>6} {'it max':>6} {'ok %':>6} {'RMSE m':>7} "
          f"{'slack':>6}  build")


def row(label: str, cons: str, s: dict, build: str) -> str:
    """One table row."""
    return (f"{label:<10} {cons:<7} {s['min']:6.1f} {s['med']:6.1f} {s['p95']:6.1f} "
            f"{s['max']:7.1f} {s['best_med']:8.1f} {s['it_med']:6.1f} {s['it_max']:6.0f} "
            f"{s['ok']:6.1f} {s['rmse']:7.2f} {s['slack']:6.2f}  {build}")


def case_rows(ctrl: NMPC, model: YachtModel, all_cases: list[Case], repeats: int,
              label: str, slack: bool = False) -> None:
    """Print one lever-table row per case: solve times, iterations, success, RMSE."""
    for case in all_cases:
        runs = [run(ctrl, model, case, seed=k) for k in range(repeats)]
        s = pooled(runs)
        it_mean = np.mean(np.concatenate([r["iters"] for r in runs]))
        print(f"{label} {case.name:<16} {s['med']:6.1f} {s['p95']:6.1f} {s['max']:7.1f} "
              f"{s['it_med']:6.1f} {it_mean:7.2f} {s['ok']:6.1f} {s['rmse']:7.2f}"
              + (f" {s['slack']:6.2f}" if slack else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="comparison case, fewer tables")
    ap.add_argument("--no-jit", action="store_true", help="interpreted solvers")
    args = ap.parse_args()
    jit = not args.no_jit
    model = YachtModel()
    all_cases = cases(model, args.quick)
    comparison = all_cases[0]
    print(f"== comparison case: {comparison.info['twa_deg']:.0f} deg off a {TWS} m/s wind, "
          f"reference {comparison.info['speed']:.2f} m/s (polar "
          f"{comparison.info['polar_speed']:.2f} m/s), goal {GOAL.tolist()} m, "
          f"{comparison.t_end:.0f} s, {args.repeats} runs each; times in ms per step")
    print(HEADER)
    default_on: dict = {}
    for solver in ("sqpmethod", "fatrop", "ipopt", "rti"):
        for cons in (None, {}):
            t0 = time.perf_counter()
            ctrl = NMPC(model, {"solver": solver, "jit": jit, "constraints": cons})
            build = f"{ctrl.build_mode}, {time.perf_counter() - t0:.1f} s"
            runs = [run(ctrl, model, comparison) for _ in range(args.repeats)]
            s = pooled(runs)
            print(row(solver, "on" if cons is not None else "off", s, build))
            if solver == "sqpmethod" and cons is not None:
                default_on = s
    met = (default_on["med"] <= 5 and default_on["p95"] <= 15 and default_on["max"] < 200
           and default_on["ok"] >= 99)
    print(f"targets (default solver, constraints on: med <= 5, p95 <= 15, max < 200 ms, "
          f">= 99 % ok): {'met' if met else 'MISSED'}")
    if args.quick:
        return

    print("\n== default solver (sqpmethod) on every case, constraints off / on")
    print(f"{'case':<16} " + HEADER)
    for case in all_cases:
        for cons in (None, {}):
            ctrl = NMPC(model, {"jit": jit, "constraints": cons})
            s = pooled([run(ctrl, model, case, seed=k) for k in range(args.repeats)])
            print(f"{case.name:<16} " + row("sqpmethod", "on" if cons is not None else "off",
                                            s, ctrl.build_mode))

    print("\n== levers: variants of the default (sqpmethod, constraints on), every case")
    variants = [("default", {}), ("angle course", {"angle_term": "course"}),
                ("hessian exact", {"hessian": "exact"}),
                ("qpsol qrqp", {"qpsol": "qrqp"}),
                ("tol_du 1e-4", {"tol_du": 1e-4, "min_step": 1e-8})]
    print(f"{'variant':<16} {'case':<16} {'med':>6} {'p95':>6} {'max':>7} {'it med':>6} "
          f"{'it mean':>7} {'ok %':>6} {'RMSE m':>7}")
    for label, extra in variants:
        ctrl = NMPC(model, {"jit": jit, "constraints": {}, **extra})
        case_rows(ctrl, model, all_cases, args.repeats, f"{label:<16}")

    print("\n== constraint forms (sqpmethod, all four families on), every case")
    forms = [("sign_locked", "receding"), ("sign_locked", "measured"), ("squared", None),
             ("abs", None)]
    print(f"{'form':<24} {'case':<16} {'med':>6} {'p95':>6} {'max':>7} {'it med':>6} "
          f"{'it mean':>7} {'ok %':>6} {'RMSE m':>7} {'slack':>6}")
    for form, rule in forms:
        cons = {"form": form} | ({"sign_rule": rule} if rule else {})
        ctrl = NMPC(model, {"jit": jit, "constraints": cons})
        label = form + (f" ({rule})" if rule else "")
        case_rows(ctrl, model, all_cases, args.repeats, f"{label:<24}", slack=True)


if __name__ == "__main__":
    main()
