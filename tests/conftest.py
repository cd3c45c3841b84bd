"""Shared pytest fixtures."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent


@pytest.fixture
def repo_root() -> Path:
    return REPO


@pytest.fixture
def fresh_registry():
    """Rebuild the process-wide registry after a test that replaced it."""
    from fmkernel import registry

    yield registry
    registry.reset_registry()


def pytest_configure(config: pytest.Config) -> None:
    # Keep matplotlib headless everywhere.
    os.environ.setdefault("MPLBACKEND", "Agg")
