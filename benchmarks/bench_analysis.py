"""Controllability analysis speed against the targets of issue 4.

Targets: the whole derivation and report (``sailnav analyze``) in < 60 s; margin evaluation
along a horizon (N = 10) and along a 45 s trajectory at 0.05 s (reported, with derivatives).
"""

import time

import casadi as ca
import numpy as np
from _timing import best_of

from sailnav.analysis.derivation import derive
from sailnav.analysis.margins import Margins
from sailnav.analysis.report import build_report


def main():
    t0 = time.perf_counter()
    d = derive()
    doc = build_report(d)
    doc.to_markdown()
    doc.to_latex()
    total = time.perf_counter() - t0
    print(f"derivation + report: {total:.1f} s (target < 60 s)")
    for k, v in d.timings.items():
        print(f"  {k:28s} {v:6.2f} s")

    t0 = time.perf_counter()
    m = Margins()
    print(f"Margins() build (smooth variant + cubic fit): {time.perf_counter() - t0:.2f} s")
    f = m.all_function()
    rng = np.random.default_rng(0)
    for n in (10, 900):
        X = np.c_[np.zeros((n, 2)), rng.uniform(-0.2, 0.2, n), rng.uniform(-3, 3, n),
                  rng.uniform(0.5, 3, n), rng.normal(0, 0.1, (n, 3))]
        U = np.c_[rng.uniform(-0.3, 0.3, n), rng.uniform(0.2, 1.2, n)]
        W = np.tile([4.0, np.pi], (n, 1))
        fm = f.map(n)
        best, med = best_of(lambda fm=fm, X=X, U=U, W=W: fm(X.T, U.T, W.T))
        x, u, w = ca.MX.sym("x", 8, n), ca.MX.sym("u", 2, n), ca.MX.sym("w", 2, n)
        jac = ca.Function("j", [x, u, w], [ca.jacobian(fm(x, u, w), x)])
        jb, jm = best_of(lambda jac=jac, X=X, U=U, W=W: jac(X.T, U.T, W.T))
        print(f"margins over {n:4d} samples: {1e3 * best:.3f} ms (median {1e3 * med:.3f}); "
              f"with the state Jacobian {1e3 * jb:.2f} ms (median {1e3 * jm:.2f})")


if __name__ == "__main__":
    main()
