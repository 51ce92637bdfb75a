"""Fixtures shared by the whole suite.

- Every test session keeps the vehicles' persisted parameters (``COAX_SITL_DATA``, read by
  ``autopilot.mavlink.params.default_params_path``) in a temporary folder, also for the
  processes it starts: a test never reads or writes a user's ``~/.local/share/coax-sitl``, and
  a parameter one test sets cannot leak into the next run.
- ``airframe``: the paper's airframe, loaded once. ``repo_root``: the checkout.

Tests that start processes or fly whole scenarios are marked ``slow``
(``pytest -m "not slow"`` is the inner loop; ``make test-fast``).
"""
from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from coax_model.airframe import Airframe, load_airframe

REPO_ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="session", autouse=True)
def sim_data_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The folder the vehicles persist their parameters in for this session."""
    path = tmp_path_factory.mktemp("coax-sitl-data")
    old = os.environ.get("COAX_SITL_DATA")
    os.environ["COAX_SITL_DATA"] = str(path)
    yield path
    if old is None:
        os.environ.pop("COAX_SITL_DATA", None)
    else:
        os.environ["COAX_SITL_DATA"] = old


@pytest.fixture(scope="session")
def airframe() -> Airframe:
    """The paper's airframe (coax_model/airframes/paper.toml)."""
    return load_airframe()


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT
