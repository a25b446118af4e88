"""Model and simulation speed against the targets of the foundation issue.

Targets: 45 s of simulated time at a 0.05 s step in < 0.2 s wall; right-hand-side
evaluations per second (reported); the model's polar, one wind speed over 37 angles, < 5 s.
"""

import time

import casadi as ca
import numpy as np
from _timing import best_of

from sailnav.control.compile import compiled_function
from sailnav.control.ocp import stage_dynamics
from sailnav.model.vpp import compute_polar
from sailnav.model.yacht import YachtModel
from sailnav.sim.simulate import Plant, simulate


def main():
    model = YachtModel()

    def wind(t):
        return np.column_stack([np.full(np.size(t), 4.0), np.full(np.size(t), np.pi)])

    x0 = np.array([0, 0, 0, np.pi / 2, 3, 0, 0, 0.0])

    def law(t, x):
        return [np.clip(-0.5 * (x[3] + np.pi / 2), -np.pi / 3, np.pi / 3), np.pi / 6]

    plant = Plant(model, wind, dt=0.05)
    simulate(plant, x0, law, 1.0, 0.2)  # warm-up
    print("== simulation: 45 s simulated, RK4 at 0.05 s (target < 0.2 s wall)")
    for dt_c in (0.05, 0.2):
        b, m = best_of(lambda dt_c=dt_c: simulate(plant, x0, law, 45.0, dt_c))
        print(f"  policy every {dt_c:.2f} s: best {b * 1e3:.1f} ms, median {m * 1e3:.1f} ms "
              f"[{'ok' if b < 0.2 else 'MISSED'}]")

    print("== right-hand side evaluations per second")
    f = model.f
    x, u, w, d = x0, np.array([0.1, 0.5]), np.array([4.0, np.pi]), np.zeros(4)
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        f(x, u, w, d)
    py = n / (time.perf_counter() - t0)
    fm = f.map(n)
    xs = np.tile(x[:, None], (1, n))
    t0 = time.perf_counter()
    fm(xs, u, w, d)
    vec = n / (time.perf_counter() - t0)
    print(f"  one Python call per evaluation: {py:,.0f} /s")
    print(f"  vectorised (Function.map over {n}): {vec:,.0f} /s")
    sim_best = best_of(lambda: simulate(plant, x0, law, 45.0, 0.2))[0]
    print(f"  inside the simulator (4 per RK4 step): {4 * 900 / sim_best:,.0f} /s")

    print("== NMPC stage: RK4 over 0.2 s on the smooth model, compiled, per stage")
    for label, us in stage_costs(model.smooth_variant).items():
        print(f"  {label}: {us:.2f} us")

    print("== model polar: one wind speed over 37 angles (target < 5 s)")
    b, m = best_of(lambda: compute_polar(model, 4.0), n=3)
    print(f"  best {b:.2f} s, median {m:.2f} s [{'ok' if b < 5 else 'MISSED'}]")


def stage_costs(model, n=2000):
    """Microseconds per stage of the NMPC's shooting step and of its Jacobian.

    The step and its Jacobian with respect to the augmented state and the input are mapped
    over ``n`` stages and compiled as the NMPC compiles its functions, so the figure is the
    generated code's, without Python's call overhead.
    """
    phi = stage_dynamics(model, 0.2, 1)
    z, u, w = (ca.MX.sym(k, phi.size1_in(i)) for i, k in enumerate("zuw"))
    jac = ca.Function("stage_jacobian", [z, u, w], [ca.jacobian(phi(z, u, w), ca.vertcat(z, u))])
    zs = np.tile(np.r_[0, 0, 0.05, 0.3, 2.0, 0.05, 0.0, 0.01, 0.0, 0.5], (n, 1)).T
    us, ws = np.tile([0.0, 0.5], (n, 1)).T, np.tile([4.0, 2.5], (n, 1)).T
    out = {}
    for label, f in (("step", phi), ("Jacobian", jac)):
        fc, _ = compiled_function(f.map(n))
        out[label] = best_of(lambda fc=fc: fc(zs, us, ws))[0] / n * 1e6
    return out


if __name__ == "__main__":
    main()
