"""Shared fixtures: where the SIMMAN 2008 data lives, and a skip when it is absent."""
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "simman2008_kvlcc2"


@pytest.fixture(scope="session")
def simman_dir() -> Path:
    """``../shared/data/simman2008_kvlcc2``; tests that need it skip where it is absent."""
    if not (DATA / "hsva").is_dir() or not (DATA / "marin").is_dir():
        pytest.skip(f"SIMMAN 2008 KVLCC2 data not found at {DATA} (CI has it; see DATA.md)")
    return DATA
