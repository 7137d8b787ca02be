"""Session fixtures: project FMUs are built once per test session, on first use, through the
build cache (an unchanged FMU is not even recompiled)."""

from __future__ import annotations

import pytest

from cosim import registry


class _BuiltFmus(dict):
    """name -> path of a built project FMU; building happens on first access."""

    def __missing__(self, name: str):
        path, _ = registry.build(name)
        self[name] = path
        return path


@pytest.fixture(scope="session")
def built_fmus() -> dict:
    return _BuiltFmus()


@pytest.fixture(scope="session")
def test_fmus(tmp_path_factory) -> dict:
    """name -> path of the conformance tests' own FMUs (tests/fmus/), built once."""
    from conformance_fmus import build_all

    return build_all(tmp_path_factory.mktemp("test_fmus"))


@pytest.fixture(scope="session")
def fmi3_fmus(tmp_path_factory) -> dict:
    """name -> path of the tests' own FMI 3.0 FMUs (tests/fmi3/), built once."""
    from fmi3_fmus import build_all

    return build_all(tmp_path_factory.mktemp("fmi3_fmus"))


@pytest.fixture(scope="session")
def fmi3_blocks(tmp_path_factory) -> dict:
    """name -> path of FMI 3.0 builds of project FMUs (fmus/fmi3_wrap.py), built on first use."""
    from fmus.fmi3_wrap import pack_fmi3

    folder = tmp_path_factory.mktemp("fmi3_blocks")

    class _Built(dict):
        def __missing__(self, name: str):
            sources, _ = registry.PROJECT_FMUS[name].sources(name, folder / "src" / name)
            self[name] = pack_fmi3(sources, folder / f"{name}.fmu")
            return self[name]

    return _Built()
