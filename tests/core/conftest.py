import pytest

from tsquad_controller.pdc import PDCController, load_controller_config
from tsquad_dynamics.operating_points import load_operating_points
from tsquad_dynamics.params import load_quad_params


@pytest.fixture(scope="session")
def params():
    return load_quad_params()


@pytest.fixture(scope="session", params=["original", "uniform"])
def ops(request):
    return load_operating_points(request.param)


@pytest.fixture(scope="session")
def controller(params, ops):
    return PDCController(params, ops, load_controller_config())
