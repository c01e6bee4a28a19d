"""Test-suite set-up: the hypothesis profiles of the property-based tests (``test_properties.py``).

CI runs a few examples per property (``DELTA_GYM_HYPOTHESIS_EXAMPLES``, default 50) so that the
suite stays fast; set the variable higher for a thorough local run, e.g.
``DELTA_GYM_HYPOTHESIS_EXAMPLES=2000 python -m pytest tests/test_properties.py``. The example
database is off (no ``.hypothesis/`` folder in the work tree); a failure prints the seed and the
falsifying example to reproduce it.
"""

import os

from hypothesis import HealthCheck, settings

settings.register_profile(
    "delta_gym",
    max_examples=int(os.environ.get("DELTA_GYM_HYPOTHESIS_EXAMPLES", "50")),
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("DELTA_GYM_HYPOTHESIS_PROFILE", "delta_gym"))
