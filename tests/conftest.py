"""Session fixtures: every project FMU is built once per test session (through the build
cache, so an unchanged FMU is not even recompiled)."""

from __future__ import annotations

import pytest

from fmus import registry


@pytest.fixture(scope="session")
def built_fmus() -> dict:
    """name -> path of every project FMU, built (or taken from the cache) once."""
    return {name: path for name, (path, _) in registry.build_all().items()}
