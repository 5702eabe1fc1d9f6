"""The serial executor runs blocks in order; bad executor settings are clear errors."""

from __future__ import annotations

import pytest

from cmrobot.errors import InputError
from cmrobot.executors import Executor


def _square(x):
    return x * x


def test_serial_map_keeps_the_order_of_the_blocks():
    assert Executor().map(_square, [3, 1, 2], progress=False) == [9, 1, 4]


@pytest.mark.parametrize("kwargs, match", [(dict(kind="threads"), "must be one of"), (dict(workers=0), "workers"),
                                           (dict(kind="serial", scheduler="tcp://127.0.0.1:1"), "needs executor 'dask'"),
                                           (dict(retries=-1), "retries")])
def test_bad_executor_settings(kwargs, match):
    with pytest.raises(InputError, match=match):
        Executor(**kwargs)
