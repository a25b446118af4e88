"""The closed loop, as the study layer names it: see :mod:`sailnav.loop`."""

from sailnav.loop.run import check_seed, run

__all__ = ["check_seed", "run"]
