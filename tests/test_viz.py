"""The pictures' layout and scales (depthfill.viz): the colour bar beside the tiles it explains, one scale
widened for flat scenes, holes in a colour the depth map never takes."""
import numpy as np
import pytest

from depthfill.viz import MIN_SPAN_M, NO_DEPTH_RGB, colorize_depth, colour_bar, depth_range, panel


def test_the_colour_bar_sits_after_the_tile_it_is_asked_to_follow():
    tiles = [np.full((200, 10, 3), v, np.uint8) for v in (10, 20, 30)]
    bar = colour_bar(200, 1.0, 2.0)  # 60 px wide
    pic = panel(tiles, ["a", "b", "c"], bar=bar, bar_after=0)
    strip = pic.shape[0] - 200
    row = pic[strip + 100]
    assert (row[:10] == 10).all()                        # tile a
    x = 10 + 4                                           # its separator, then the bar
    np.testing.assert_array_equal(pic[strip:, x:x + 60], bar)
    assert (row[x + 60 + 8:x + 60 + 8 + 10] == 20).all()  # then tile b
    last = panel(tiles, ["a", "b", "c"], bar=bar)        # default: after the last tile
    np.testing.assert_array_equal(last[strip:, -8 - 60:-8], bar)
    with pytest.raises(ValueError, match="bar_after"):
        panel(tiles, ["a", "b", "c"], bar=bar, bar_after=3)


def test_tiny_tiles_are_magnified_by_a_whole_factor():
    tile = np.arange(48 * 64 * 3, dtype=np.uint32).reshape(48, 64, 3).astype(np.uint8)
    pic = panel([tile], ["tiny"])
    assert pic.shape[1] == 4 * 64 + 4 and pic.shape[0] - 4 * 48 > 0      # 48 px -> 192 (>= MIN_TILE_PX)
    np.testing.assert_array_equal(pic[-4 * 48:, :4 * 64][::4, ::4], tile)  # nearest: every pixel kept


def test_one_scale_for_flat_scenes_and_grey_holes():
    flat = np.full((8, 8), 1.5, np.float32)
    flat[0, 0] = 1.502
    lo, hi = depth_range(flat)
    assert hi - lo == pytest.approx(MIN_SPAN_M) and lo < 1.5 < 1.502 < hi
    d = np.array([[0.0, 1.0], [2.0, 3.0]], np.float32)
    assert depth_range(d) == pytest.approx(tuple(np.percentile([1.0, 2.0, 3.0], [1, 99])))
    rgb = colorize_depth(d, vmin=1.0, vmax=3.0)
    assert tuple(rgb[0, 0]) == NO_DEPTH_RGB
    assert not (rgb[1:].reshape(-1, 3) == NO_DEPTH_RGB).all(axis=1).any()  # no depth takes the holes' colour


def test_colorize_depth_defaults_to_depth_range_and_greys_nan():
    """Its own default range was the plain percentiles (a flat wall's millimetres stretched over the whole colour
    map) and inf / NaN took a colour; it is depth_range's now, and they are holes."""
    flat = np.full((8, 8), 1.5, np.float32)
    flat[0, 0] = 1.502
    lo, hi = depth_range(flat)
    np.testing.assert_array_equal(colorize_depth(flat), colorize_depth(flat, vmin=lo, vmax=hi))
    assert len({tuple(c) for c in colorize_depth(flat).reshape(-1, 3)}) <= 2  # 2 mm apart: (nearly) one colour
    d = np.array([[np.nan, np.inf], [2.0, 3.0]], np.float32)
    rgb = colorize_depth(d)
    assert tuple(rgb[0, 0]) == NO_DEPTH_RGB and tuple(rgb[0, 1]) == NO_DEPTH_RGB
    assert tuple(rgb[1, 0]) != NO_DEPTH_RGB and tuple(rgb[1, 0]) != tuple(rgb[1, 1])
