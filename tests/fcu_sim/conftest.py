import pytest

from fcu_sim.harness import Simulation
from learnfly.px4 import NavState


def hovering(vehicle: str = "antx", seed: int = 1, altitude: float = 2.0, **kw) -> Simulation:
    """A simulation with the vehicle armed and holding at ``altitude`` m."""
    sim = Simulation.create(vehicle, seed=seed, **kw)
    assert sim.arm()
    assert sim.takeoff(altitude)
    assert sim.run_until(lambda s: s.nav_state == NavState.AUTO_LOITER, 20.0)
    sim.run(3.0)
    return sim


@pytest.fixture
def antx_hovering() -> Simulation:
    return hovering()


@pytest.fixture
def hover():
    """The :func:`hovering` factory, for tests that choose vehicle and seed."""
    return hovering
