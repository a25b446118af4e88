"""Model and simulation speed against the targets of the foundation issue.

Targets: 45 s of simulated time at a 0.05 s step in < 0.2 s wall; right-hand-side
evaluations per second (reported); the model's polar, one wind speed over 37 angles, < 5 s.
"""

import time

import numpy as np
from _timing import best_of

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

    print("== model polar: one wind speed over 37 angles (target < 5 s)")
    b, m = best_of(lambda: compute_polar(model, 4.0), n=3)
    print(f"  best {b:.2f} s, median {m:.2f} s [{'ok' if b < 5 else 'MISSED'}]")


if __name__ == "__main__":
    main()
