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
