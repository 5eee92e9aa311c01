"""The shared checks of user input: actions of real numbers only, discrete actions shown
as given, output files."""

from __future__ import annotations

import argparse

import numpy as np
import pytest
from gymnasium import spaces

from iarc_gym.checks import (
    arg_file,
    check_actions,
    check_discrete_actions,
    check_space_actions,
)


@pytest.mark.parametrize(
    "good",
    [
        [0.5, -1, 0],
        (1, 2, 3),
        np.zeros(3, np.float16),
        np.arange(3, dtype=np.int8),
        np.arange(3, dtype=np.uint64),
        np.zeros(3, np.longdouble),
    ],
)
def test_floats_and_ints_of_any_width_are_actions(good):
    a = check_actions(good, (3,))
    assert a.dtype == np.float64 and a.shape == (3,)
    np.testing.assert_array_equal(a, np.asarray(good, np.float64))


@pytest.mark.parametrize(
    "bad, named",
    [
        (None, "is None"),
        ([0.0, None, 0.0], "contains None"),
        (np.zeros(3, bool), "bool"),
        ([True, 0.5, 0.0], "bool"),  # numpy would read it as [1.0, 0.5, 0.0]
        (np.zeros(3, complex), "complex"),
        ([1j, 0, 0], "complex"),
        (np.array(["1", "2", "3"]), "str"),
        (["0.5", 0, 0], "str"),
        ([b"1", 0, 0], "bytes"),
        (np.zeros(3, object), "object"),
        (np.zeros(3, "datetime64[s]"), "datetime"),
    ],
)
def test_anything_else_is_a_type_error_that_names_it(bad, named):
    with pytest.raises(TypeError, match=named) as err:
        check_actions(bad, (3,))
    assert "NaN" not in str(err.value)


def test_shape_and_values_are_value_errors():
    with pytest.raises(ValueError, match="shape"):
        check_actions(np.zeros((3, 2)), (2, 3))
    with pytest.raises(ValueError, match="cannot be read"):
        check_actions([[1, 2], [3]], (2, 2))
    with pytest.raises(ValueError, match="NaN or inf"):
        check_actions([0.0, np.inf, 0.0], (3,))
    assert np.isnan(check_actions([0.0, np.nan, 0.0], (3,), finite=False)[1])


def test_discrete_actions_are_integers_shown_as_given():
    np.testing.assert_array_equal(check_discrete_actions([3.0, 0, 20], (3,), 21), [3, 0, 20])
    assert check_discrete_actions(np.uint8(7), (), 21).dtype == np.int64
    for bad, msg in [
        (1e30, r"got 1e\+30"),
        (2.5, "integers in"),
        (np.inf, "got inf"),
        (-1, "got -1"),
        (2**64 - 1, str(2**64 - 1)),
        (21, "got 21"),
    ]:
        dtype = np.uint64 if bad == 2**64 - 1 else None
        with pytest.raises(ValueError, match=msg) as err:
            check_discrete_actions(np.asarray(bad, dtype), (), 21)
        assert "9223372036854775808" not in str(err.value)
    with pytest.raises(ValueError, match=r"got 30, 40, 50, 60, 70 and 2 more"):
        check_discrete_actions(np.arange(30, 100, 10), (7,), 21)
    for bad, named in [(True, "bool"), (None, "None"), ("3", "str"), (3 + 0j, "complex")]:
        with pytest.raises(TypeError, match=named):
            check_discrete_actions(bad, (), 21)


def test_a_space_picks_its_check():
    assert check_space_actions(4, spaces.Discrete(3, start=2)).item() == 4
    with pytest.raises(ValueError, match=r"\[2, 4\], got 5"):
        check_space_actions(5, spaces.Discrete(3, start=2))
    box = spaces.Box(-1, 1, (3,))
    assert check_space_actions(np.zeros((4, 3), np.int32), box, (4,)).dtype == np.float64
    with pytest.raises(TypeError, match="bool"):
        check_space_actions(np.zeros((4, 3), bool), box, (4,))


def test_an_output_file_is_named_and_not_a_folder(tmp_path):
    assert arg_file(str(tmp_path / "demo.mp4")) == str(tmp_path / "demo.mp4")
    for bad in ("", "  ", str(tmp_path), str(tmp_path / "new") + "/"):
        with pytest.raises(argparse.ArgumentTypeError):
            arg_file(bad)


@pytest.mark.parametrize("size", [1, 3, 16, 17, 3072])
def test_all_finite_finds_every_nan_and_inf_at_every_size(size):
    from iarc_gym.checks import all_finite

    a = np.full(size, 1e308)  # large but finite: no sum may overflow into a false alarm
    assert all_finite(a) and all_finite(a.reshape(size, 1))
    for bad in (np.nan, np.inf, -np.inf):
        for at in {0, size // 2, size - 1}:
            b = a.copy()
            b[at] = bad
            assert not all_finite(b) and not all_finite(b.reshape(size, 1))
