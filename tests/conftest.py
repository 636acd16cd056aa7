import numpy as np
import pytest

from tripend_pin import CartPendulum, Parameters


@pytest.fixture(scope="session")
def robot():
    return CartPendulum.default()


@pytest.fixture(scope="session")
def experimental():
    return CartPendulum.from_parameters(Parameters.preset("experimental"))


@pytest.fixture
def rng():
    return np.random.default_rng(20261215)


def random_state(rng, n_links, scale=np.pi, speed=3.0):
    q = np.concatenate([[rng.uniform(-0.5, 0.5)], rng.uniform(-scale, scale, n_links)])
    v = rng.uniform(-speed, speed, n_links + 1)
    return q, v


@pytest.fixture(scope="session", autouse=True)
def _design_cache(tmp_path_factory):
    """Automatic designs cache into a folder of this test session, never into the user's home."""
    mp = pytest.MonkeyPatch()
    mp.setenv("TRIPEND_CACHE", str(tmp_path_factory.mktemp("design-cache")))
    yield
    mp.undo()
