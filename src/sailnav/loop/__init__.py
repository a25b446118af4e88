"""The closed loop: one run of a scenario for one seed, as a pipeline of small pieces.

- :mod:`~sailnav.loop.environment`: the wind and waves realised from the seed;
- :mod:`~sailnav.loop.references`: what the controller tracks at each step (rollout by
  clock or progress, or online re-planning);
- :mod:`~sailnav.loop.measurement`: what the controller measures;
- :mod:`~sailnav.loop.recorder`: the per-step records;
- :mod:`~sailnav.loop.run`: :func:`run`, which wires them to the controller and the plant.
"""

from sailnav.loop.run import check_seed, initial_state, run

__all__ = ["check_seed", "initial_state", "run"]
