"""The minimum-expected-time stochastic sailing planner (Miles and Vladimirsky)."""
