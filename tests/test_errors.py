"""The library's errors survive pickling, as a Dask worker's error must to reach the client."""

import inspect
import pickle

import pytest

from rastercli import errors
from rastercli.errors import AssetError, MeshError, RastercliError, RenderError, SceneError

EXAMPLES = [
    RastercliError("cannot find ffmpeg"),
    SceneError("camera.fov", "must be in (0, 180), got 180", "scene.toml"),
    SceneError(None, "invalid TOML: Expected '='"),
    MeshError("car.obj", "face index 9 is out of range", line=12),
    MeshError("car.obj", "no triangles"),
    AssetError("car.png: cannot read the image"),
    RenderError("the buffers do not fit in memory"),
]


def test_every_error_type_has_an_example():
    types = {cls for _, cls in inspect.getmembers(errors, inspect.isclass)
             if issubclass(cls, RastercliError)}
    assert types == {type(e) for e in EXAMPLES}


@pytest.mark.parametrize("error", EXAMPLES, ids=lambda e: type(e).__name__)
def test_errors_round_trip_through_pickle(error):
    copy = pickle.loads(pickle.dumps(error))
    assert type(copy) is type(error)
    assert str(copy) == str(error) and copy.args == error.args
    assert vars(copy) == vars(error)
