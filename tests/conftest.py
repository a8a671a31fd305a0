"""Shared test fixtures: the shared data folder (skip locally, fail under CI when absent), a
real server on loopback and a tiny case. Async tests are plain `async def test_...`: they run
on pytest-asyncio's loop (asyncio_mode = "auto" in pyproject.toml)."""

from pathlib import Path

import pytest

from husp.cases import Case, save_case
from husp.paths import in_ci, shared_dir
from tests.cases_fixtures import tiny_case
from tests.server_helpers import running_server


def require_shared(*parts: str) -> Path:
    """Path to a file or folder in ../shared; skips the test when it is absent, except under
    CI, where the absence fails it."""
    path = shared_dir().joinpath(*parts)
    if not path.exists():
        reason = f"shared data not found: {path}"
        if in_ci():
            pytest.fail(reason + " (CI=true: shared data must be present)")
        pytest.skip(reason)
    return path


@pytest.fixture
def shared():
    return require_shared


def require_huspd() -> None:
    """The firmware's daemon (`make firmware`): skip without it, except under CI."""
    from husp.probe.virtual import huspd_path

    if not huspd_path().exists():
        if in_ci():
            pytest.fail(f"{huspd_path()} missing under CI: `make firmware` must build it")
        pytest.skip(f"{huspd_path()} not built (make firmware)")


@pytest.fixture
def tiny() -> Case:
    """The tiny synthetic case (tests/cases_fixtures.py), with frames and a volume."""
    return tiny_case()


@pytest.fixture
def tiny_library(tmp_path, tiny) -> Path:
    """A case library folder holding the tiny case as tiny/."""
    root = tmp_path / "cases"
    save_case(tiny, root / "tiny")
    return root


@pytest.fixture
async def server(tmp_path):
    """(base_url, hub) of the real server on 127.0.0.1 with no cases and no probe."""
    async with running_server(tmp_path) as (url, hub):
        yield url, hub
