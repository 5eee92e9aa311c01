"""The top-down renderer draws a state and never changes it."""

from __future__ import annotations

import numpy as np
import pytest

from iarc_gym.envs.mission7a import Mission7Batch
from iarc_gym.render.topdown import render_topdown


def test_draws_lines_robots_and_uav_without_touching_the_state():
    batch = Mission7Batch(1)
    batch.seed(0, 0)
    batch.reset()
    batch.state.uav_pos[0, 0] = (3.0, 3.0, 1.0)
    ws = batch.world_state(0)
    before = {k: np.array(v, copy=True) for k, v in ws.items()}
    img = render_topdown(ws, batch.rules, batch.uav.body_radius, size=400)
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8
    for k, v in before.items():
        np.testing.assert_array_equal(np.asarray(ws[k]), v)
    margin = int(0.06 * 400)
    top = img[margin - 1 : margin + 2, 100:300]
    bottom = img[400 - margin - 2 : 400 - margin + 1, 100:300]
    assert (top[..., 1] > 150).any() and (top[..., 0] < 80).any()  # green line
    assert (bottom[..., 0] > 180).any() and (bottom[..., 1] < 80).any()  # red line
    # a target's colour appears near the centre
    c = img[180:220, 180:220]
    assert ((c[..., 0] > 180) & (c[..., 1] < 90)).any()


def test_rejects_tiny_images():
    batch = Mission7Batch(1)
    batch.reset()
    with pytest.raises(ValueError, match="size"):
        render_topdown(batch.world_state(0), batch.rules, size=10)


def test_legend_keeps_the_image_square_and_names_every_colour():
    """With the legend (the envs' render) the arena shrinks above a strip that shows a
    swatch of each target mode's colour, the edges and the UAV; drawing is deterministic."""
    from iarc_gym.render.topdown import _GREEN, _TARGET, _UAV

    batch = Mission7Batch(1)
    batch.seed(0, 0)
    batch.reset()
    ws = batch.world_state(0)
    plain = render_topdown(ws, batch.rules, batch.uav.body_radius, size=400)
    img = render_topdown(ws, batch.rules, batch.uav.body_radius, size=400, legend=True)
    again = render_topdown(ws, batch.rules, batch.uav.body_radius, size=400, legend=True)
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8
    np.testing.assert_array_equal(img, again)
    assert not np.array_equal(img, plain)
    # the arena's red (south) line sits above the strip; below it only the legend is drawn
    red_rows = np.nonzero(((img[..., 0] > 180) & (img[..., 1] < 80)).sum(axis=1) > 100)[0]
    assert red_rows.size and red_rows.max() < 400 - 60
    strip = img[red_rows.max() + 3 :]

    def has(col):
        return (np.abs(strip.astype(int) - np.array(col)).sum(axis=-1) < 30).any()

    for col in (*_TARGET.values(), _GREEN, _UAV[0]):
        assert has(col), col
    assert not has(_UAV[1])  # one UAV: no second UAV in the legend
