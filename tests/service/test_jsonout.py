"""The service's JSON encoder: every float reads back to the same bits (the shortest form),
NaN and infinities as null, numpy arrays and scalars as plain lists and numbers -- the same
document as the standard library's json with those rules."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from cmrobot.service.jsonout import decode_json, encode_json, plain


def test_floats_read_back_to_the_same_bits():
    rng = np.random.default_rng(3)
    values = rng.standard_normal(20_000) * 10.0 ** rng.integers(-300, 300, 20_000)
    values[:6] = [5e-324, -0.0, 1e16, 1e-5, 0.1, np.finfo(float).max]
    back = np.array(json.loads(encode_json({"x": values}))["x"])
    assert back.tobytes() == values.tobytes()


def test_the_standard_librarys_document():
    @dataclasses.dataclass(frozen=True)
    class Point:
        x_m: float
        tags: tuple

    content = {"a": [1.5, float("nan"), float("inf")], "arr": np.array([[1.0, np.nan], [2.0, 3.0]]), "n": np.int64(3),
               "f": np.float32(0.5), "b": np.bool_(True), 4: "four", "p": Point(0.25, ("u", None)), "s": "Å∂"}
    expected = json.loads(json.dumps(plain(content), allow_nan=False))
    assert json.loads(encode_json(content)) == expected
    assert json.loads(encode_json(content))["a"] == [1.5, None, None]


def test_request_bodies_read_as_the_standard_library_reads_them():
    rng = np.random.default_rng(5)
    values = rng.standard_normal((2000, 4)) * 10.0 ** rng.integers(-300, 300, (2000, 4))
    body = json.dumps({"theta_rad": values.tolist(), "long": "1." + "3" * 40, "x": 1.2345678901234567890123e-7,
                       "big": 10**30, "s": "Å∂"}).encode()
    got = decode_json(body)
    assert got == json.loads(body)
    assert np.array(got["theta_rad"]).tobytes() == values.tobytes()
    assert decode_json(b'{"a": "\\ud800"}') == {"a": "\ud800"}  # a lone surrogate: the standard library's reading
    for bad in (b"{", b'{"a": 1,}', b"[1 2]"):
        with pytest.raises(json.JSONDecodeError) as info:
            decode_json(bad)
        with pytest.raises(json.JSONDecodeError) as expected:
            json.loads(bad)
        assert str(info.value) == str(expected.value)
