"""Controllers: NMPC (baseline and controllability-aware) and guidance baselines."""
