"""Shared fixtures. Real recordings are read from SPALL_DATA_DIR (default ../shared/data)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import pytest
from hypothesis import settings

matplotlib.use("Agg")

# Property tests are reproducible: the same examples on every machine and every run (a failure seen
# once is seen again); individual tests still set their own max_examples.
settings.register_profile("spall", derandomize=True, deadline=None)
settings.load_profile("spall")

PROJECT_ROOT = Path(__file__).resolve().parents[1]


def data_dir() -> Path:
    """The real-data folder: $SPALL_DATA_DIR, else ../shared/data beside the project."""
    env = os.environ.get("SPALL_DATA_DIR")
    return Path(env) if env else (PROJECT_ROOT.parent / "shared" / "data")


@pytest.fixture(scope="session")
def real_data_dir() -> Path:
    path = data_dir()
    if not path.is_dir():
        pytest.skip(f"real recordings not found at {path} (set SPALL_DATA_DIR to the shared/data folder)")
    return path
