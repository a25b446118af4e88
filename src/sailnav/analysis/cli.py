"""``sailnav analyze``: the controllability derivation as a Markdown (and LaTeX) report."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from sailnav.cliargs import number_arg, seed_arg

__all__ = ["analyze_main"]


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sailnav analyze",
        description="Lie-algebraic controllability analysis of the yacht model (the paper's "
                    "Section III-A): brackets, det M1 for the paper's and the model's "
                    "drift, the surge-degenerate configuration, the fifth row of M0, the "
                    "degraded region and surge feasibility. Prints Markdown.")
    p.add_argument("--boat", default=None, help="boat TOML file (default: the 12 m yacht)")
    p.add_argument("--output", "-o", default=None,
                   help="write the Markdown report to this file instead of printing it")
    p.add_argument("--latex", default=None, metavar="FILE",
                   help="also write the report as a standalone LaTeX document")
    p.add_argument("--speed-range", type=number_arg(0.0, 30.0), nargs=2, default=None,
                   metavar=("LO", "HI"),
                   help="hull speeds (m/s) of the cubic F_rh fit (default 0 4)")
    p.add_argument("--eps-v", type=number_arg(0.0, 1.0, lo_open=True), default=None,
                   help="sway margin eps_v (m/s), in (0, 1]")
    p.add_argument("--eps-r", type=number_arg(0.0, 1.0, lo_open=True), default=None,
                   help="yaw-rate margin eps_r (rad/s), in (0, 1]")
    p.add_argument("--kappa-scale", type=number_arg(0.0, 1.0e6, lo_open=True), default=None,
                   help="s0 of kappa(s) = s+^2 / (s+^2 + s0^2), N, in (0, 1e6]")
    p.add_argument("--seed", type=seed_arg(), default=0,
                   help="seed of the numeric sample states, 0 to 2**63 - 1")
    return p


def analyze_main(argv: list[str] | None = None) -> int:
    """Entry point of ``sailnav analyze``.

    Parameters
    ----------
    argv
        Arguments after ``analyze`` (``None``: ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status (0 on success, 2 on bad input).
    """
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    from sailnav.analysis.derivation import derive
    from sailnav.analysis.margins import MarginSettings
    from sailnav.analysis.report import build_report
    from sailnav.errors import ConfigError, OutputError
    from sailnav.exitcodes import ExitCode
    from sailnav.io import atomic_write_text, ensure_writable
    from sailnav.model.params import load_boat
    from sailnav.model.yacht import YachtModel

    try:
        for opt, target in (("--output", args.output), ("--latex", args.latex)):
            if target:
                try:
                    is_dir = Path(target).is_dir()
                except OSError as exc:  # e.g. a name longer than the file system allows
                    raise OutputError(f"{opt} {target}: {exc.strerror or exc}",
                                      path=None) from exc
                if is_dir:
                    raise OutputError(f"{opt} {target}: is a folder; give a file name",
                                      path=target)
                ensure_writable(Path(target).parent, opt)
    except OutputError as exc:
        print(f"sailnav analyze: error: {exc}", file=sys.stderr)
        return int(ExitCode.OUTPUT)
    t0 = time.perf_counter()
    try:
        model = YachtModel(load_boat(args.boat))
        changes = {k: v for k, v in (("eps_v", args.eps_v), ("eps_r", args.eps_r),
                                     ("kappa_scale", args.kappa_scale))
                   if v is not None}
        if args.speed_range is not None:
            changes["speed_range"] = tuple(args.speed_range)
        settings = MarginSettings(**changes)
        derivation = derive(model, settings=settings, seed=args.seed)
    except (ConfigError, ValueError) as exc:
        print(f"sailnav analyze: error: {exc}", file=sys.stderr)
        return int(ExitCode.BAD_INPUT)
    doc = build_report(derivation)
    md = doc.to_markdown()
    if args.output:
        path = atomic_write_text(args.output, md)
        print(f"wrote {path}")
    else:
        sys.stdout.write(md)
    if args.latex:
        path = atomic_write_text(Path(args.latex), doc.to_latex())
        print(f"wrote {path}", file=sys.stderr if not args.output else sys.stdout)
    print(f"analysis finished in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(analyze_main())
