"""Shared pytest set-up: hypothesis profiles, the import path and OpenMP's wait policy.

The `ci` profile is derandomised (the same examples every run) and has no deadline: the CI
machine is shared and noisy, so wall-clock limits on single examples would be flaky. It is
chosen when the environment variable CI is set (as `.ci/run` does), or with
`HYPOTHESIS_PROFILE=ci`.
"""

import os
import sys

from hypothesis import HealthCheck, settings

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
import openmp  # noqa: E402, F401  (before any test imports torch, as the command line does)

settings.register_profile("dev", max_examples=100, deadline=None)
settings.register_profile(
    "ci",
    max_examples=100,
    deadline=None,
    derandomize=True,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))
