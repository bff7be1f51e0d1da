"""Fixtures for the client tests: stand-in zenoh replicas in subprocesses, a small synthetic frame."""

from __future__ import annotations

import pytest

from fuzzygrasp.client.synthetic import synthetic_scene
from tests.client.helpers import Replica


@pytest.fixture
def replicas():
    started: list[Replica] = []

    def start(replica_id: str, behaviour: str = "ok") -> Replica:
        r = Replica(replica_id, behaviour)
        started.append(r)
        return r

    yield start
    for r in started:
        r.stop()


@pytest.fixture(scope="session")
def small_scene():
    return synthetic_scene(64, 48, fx=200.0, fy=200.0)
