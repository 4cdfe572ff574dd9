import os
from pathlib import Path

import numpy as np
import pytest

SHARED = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"


def shared_file(*parts: str) -> Path:
    path = SHARED.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"real recording {path} not available (../shared/data is missing)")
    return path


@pytest.fixture
def rng():
    return np.random.default_rng(1234)


# Hypothesis (fuzz tests): a bounded default run; EVENTDC_FUZZ=thorough (or `make test-slow`, whose
# @slow fuzz tests load this profile themselves) tries many more examples.
from hypothesis import HealthCheck, settings as _hyp_settings  # noqa: E402

_hyp_settings.register_profile("eventdc", max_examples=40, deadline=None, derandomize=True, database=None,
                               suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                      HealthCheck.too_slow])
_hyp_settings.register_profile("eventdc-thorough", max_examples=1000, deadline=None, database=None,
                               suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                      HealthCheck.too_slow])
_hyp_settings.load_profile("eventdc-thorough" if os.environ.get("EVENTDC_FUZZ") == "thorough" else "eventdc")
