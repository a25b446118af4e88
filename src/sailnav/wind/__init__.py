"""True-wind processes (constant, stochastic direction, scripted shifts, gusts) and waves."""
