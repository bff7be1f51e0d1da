"""Fixtures: a loopback router standing in for rmw_zenohd, a real planning service, the SDK, a robot session."""

from __future__ import annotations

import pytest
import zenoh

from fuzzygrasp.client import GraspClient
from fuzzygrasp.client.synthetic import synthetic_scene
from fuzzygrasp.client.testing import ServiceProcess, free_port, service_available
from tests.client.ros2 import robot


@pytest.fixture(scope="module")
def router():
    """(session, endpoint): a zenoh router on a free loopback port, multicast scouting off."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session = zenoh.open(robot.config("router", listen=[endpoint]))
    yield session, endpoint
    session.close()


@pytest.fixture(scope="module")
def service():
    if not service_available():
        pytest.skip("the planning service is not installed (pip install fuzzygrasp[service])")
    with ServiceProcess(workers=1, http=False) as svc:
        yield svc


@pytest.fixture(scope="module")
def grasp_client(service):
    with GraspClient(service.zenoh_url, timeout_s=20.0) as gc:
        yield gc


@pytest.fixture
def robot_session(router):
    """A robot's session: a client of the router, as rmw_zenoh's sessions reach other hosts."""
    session = zenoh.open(robot.config("client", connect=[router[1]]))
    yield session
    session.close()


@pytest.fixture(scope="session")
def scene():
    return synthetic_scene(160, 120)


@pytest.fixture(scope="session")
def msgs():
    return robot.Msgs(robot.store())
