"""Test-suite set-up: the hypothesis profiles of the property-based tests (``test_properties.py``).

CI runs a few examples per property (``DELTA_GYM_HYPOTHESIS_EXAMPLES``, default 50) so that the
suite stays fast; set the variable higher for a thorough local run, e.g.
``DELTA_GYM_HYPOTHESIS_EXAMPLES=2000 python -m pytest tests/test_properties.py``. The example
database is off (no ``.hypothesis/`` folder in the work tree); a failure prints the seed and the
falsifying example to reproduce it.

With pytest-xdist installed (the ``test`` extra), ``python -m pytest`` runs one worker per core, each
test file on one worker (its module fixtures built once); ``-n 0`` runs in one process (``--pdb`` needs
it). Without pytest-xdist the tests run in one process.
"""

import os

import pytest
from hypothesis import HealthCheck, settings


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """``-n auto --dist loadfile`` unless ``-n`` was given, where pytest-xdist is installed."""
    if not config.pluginmanager.hasplugin("xdist") or hasattr(config, "workerinput"):
        return  # no xdist, or this is one of its workers
    if config.option.numprocesses is None:
        config.option.numprocesses = "auto"
        if config.option.dist == "no":
            config.option.dist = "loadfile"


settings.register_profile(
    "delta_gym",
    max_examples=int(os.environ.get("DELTA_GYM_HYPOTHESIS_EXAMPLES", "50")),
    deadline=None,
    database=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("DELTA_GYM_HYPOTHESIS_PROFILE", "delta_gym"))
