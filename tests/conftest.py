"""Shared fixtures: where the SIMMAN 2008 data lives, and a skip when it is absent."""
from pathlib import Path

import pytest

from shipid.io.simman import simman2008_dir

DATA = simman2008_dir()


@pytest.fixture(scope="session")
def simman_dir() -> Path:
    """The SIMMAN 2008 data (``shipid.io.simman.simman2008_dir``: ``$SHIPID_SIMMAN2008`` or
    ``../shared/data/simman2008_kvlcc2``); tests that need it skip where it is absent."""
    if not (DATA / "hsva").is_dir() or not (DATA / "marin").is_dir():
        pytest.skip(f"SIMMAN 2008 KVLCC2 data not found at {DATA} (CI has it; see DATA.md)")
    return DATA
