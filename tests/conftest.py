import os
from pathlib import Path

from hypothesis import HealthCheck, Phase, settings
from hypothesis.database import DirectoryBasedExampleDatabase

os.environ.setdefault("MPLBACKEND", "Agg")

# Hypothesis profiles of the property-based fuzzers (tests/fuzz), chosen with the
# HYPOTHESIS_PROFILE environment variable: "default" (the suite; small) or "thorough"
# (benchmarks/bench_fuzz.py; >= 1000 examples per loader). Examples found are kept under
# .pytest_cache so that a failure replays first on the next run.
_DB = DirectoryBasedExampleDatabase(str(Path(__file__).resolve().parents[1] / ".pytest_cache"
                                        / "hypothesis"))
_COMMON = {"deadline": None, "database": _DB, "print_blob": True,
           "suppress_health_check": [HealthCheck.too_slow, HealthCheck.data_too_large,
                                     HealthCheck.filter_too_much]}
settings.register_profile("default", max_examples=30, **_COMMON)
settings.register_profile("thorough", max_examples=1000, **_COMMON)
settings.register_profile("ci", max_examples=30, phases=[Phase.explicit, Phase.generate],
                          **{**_COMMON, "database": None})
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
