"""Hypothesis profiles: ``ci`` (fast, derandomized; the default) and ``fuzz`` (long, random).

Choose with HYPOTHESIS_PROFILE=fuzz python -m pytest.
"""

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", max_examples=25, derandomize=True, deadline=None, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile("fuzz", max_examples=2000, deadline=None, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))
