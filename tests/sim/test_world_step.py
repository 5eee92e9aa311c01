"""World.step's ``active`` mask and the packed state the kernels unpack."""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap

import numpy as np
import pytest
from world_helpers import make_world

from iarc_gym.sim import world as world_module
from iarc_gym.sim.state import WorldState
from iarc_gym.sim.world import PARALLEL_THRESHOLD, STEP_FIELDS


def snapshot(w, b):
    return {name: np.array(a[b]) for name, a in w.state.arrays().items()}


def assert_bit_identical(before, after):
    for name, a in before.items():
        assert a.dtype == after[name].dtype
        assert a.tobytes() == after[name].tobytes(), name


@pytest.mark.parametrize("n_worlds", [3, PARALLEL_THRESHOLD])  # serial and parallel kernels
def test_inactive_worlds_are_left_exactly_unchanged(n_worlds):
    w = make_world(n_uavs=1, n_worlds=n_worlds, seed=5)
    w.state.uav_pos[:, 0] = (0.0, 0.0, 0.05)  # low over the targets: touches and blocks
    for _ in range(30):  # leave the start so that every array holds something
        w.step(0.1)
    active = np.ones(n_worlds, bool)
    active[1] = False
    before = [snapshot(w, b) for b in range(n_worlds)]
    for _ in range(20):
        w.step(0.1, active)
    assert_bit_identical(before[1], snapshot(w, 1))
    for b in (0, n_worlds - 1):
        after = snapshot(w, b)
        assert after["time"] == pytest.approx(before[b]["time"] + 2.0)
        assert not np.array_equal(after["target_pos"], before[b]["target_pos"])
    # stepping it again later continues where it stopped
    w.step(0.1, ~active)
    assert snapshot(w, 1)["time"] == pytest.approx(before[1]["time"] + 0.1)


def test_active_none_steps_every_running_world():
    a = make_world(n_worlds=2, seed=3)
    b = make_world(n_worlds=2, seed=3)
    for _ in range(10):
        a.step(0.1)
        b.step(0.1, np.ones(2, bool))
    for name, arr in a.state.arrays().items():
        np.testing.assert_array_equal(arr, getattr(b.state, name), err_msg=name)


@pytest.mark.parametrize(
    "active",
    [np.ones(3, bool), np.ones((2, 1), bool), np.ones(2, np.int64), [1, 0], np.ones(2)],
)
def test_active_must_be_a_bool_array_of_shape_b(active):
    w = make_world(n_worlds=2)
    t = w.state.time.copy()
    with pytest.raises(ValueError, match="active"):
        w.step(0.1, active)
    np.testing.assert_array_equal(w.state.time, t)


def test_step_fields_are_the_world_state_fields_but_uav_extra_in_order():
    names = [f.name for f in dataclasses.fields(WorldState)]
    assert "uav_extra" in names
    names.remove("uav_extra")
    assert list(STEP_FIELDS) == names


def unpacked_names(fn):
    """Names of the tuple that ``fn`` unpacks its ``st`` argument into."""
    fn = getattr(fn, "py_func", fn)
    tree = ast.parse(textwrap.dedent(inspect.getsource(fn)))
    found = [
        node
        for node in ast.walk(tree)
        if isinstance(node, ast.Assign)
        and isinstance(node.value, ast.Name)
        and node.value.id == "st"
    ]
    assert len(found) == 1, f"{fn.__name__} must unpack st exactly once"
    (target,) = found[0].targets
    assert isinstance(target, ast.Tuple)
    return [elt.id for elt in target.elts]


@pytest.mark.parametrize("kernel", ["step_world", "_step_batch", "_reset_worlds"])
def test_kernels_unpack_the_packed_state_in_step_fields_order(kernel):
    assert unpacked_names(getattr(world_module, kernel)) == list(STEP_FIELDS)


def test_packed_holds_the_state_arrays_in_step_fields_order():
    w = make_world(n_uavs=2)
    assert len(w.packed) == len(STEP_FIELDS)
    for name, arr in zip(STEP_FIELDS, w.packed, strict=True):
        assert arr is getattr(w.state, name), name
