"""Suite-wide fixtures: free ports (:mod:`tests.ports`)."""

from __future__ import annotations

import pytest

from tests.ports import ArenaPorts


@pytest.fixture
def arena_ports() -> ArenaPorts:
    """A fresh :class:`tests.ports.ArenaPorts` (every port probed free)."""
    return ArenaPorts.probe()
