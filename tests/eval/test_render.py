"""render: the GIF of an episode has one frame per recorded frame, and the drawing shows
the room palette, the frontier and the target's probability."""

from __future__ import annotations

import numpy as np
import pytest

from semsearch.eval import run_episode
from semsearch.eval.render import (
    FRONTIER_COLOUR,
    ROOM_ALPHA,
    ROOM_PALETTE,
    Frame,
    Recorder,
    render_frame,
    write_gif,
)
from tests.sim._worlds import two_room_world

PIL = pytest.importorskip("PIL")
from PIL import Image  # noqa: E402


@pytest.fixture(scope="module")
def frames() -> list[Frame]:
    rec = Recorder(every=2.0, target="Television")
    res = run_episode(two_room_world(), (0.4, 2.5, np.pi), "Television", "full", 0, 120.0, on_step=rec)
    assert res.sim_time > 4.0
    return rec.frames


def _has(img: np.ndarray, colour, tol: int = 6) -> int:
    return int(np.sum(np.all(np.abs(img.astype(int) - np.asarray(colour)) <= tol, axis=-1)))


def test_write_gif_frame_count_and_size(frames, tmp_path):
    out = tmp_path / "episode.gif"
    write_gif(frames, out, title="Television in two_rooms")
    with Image.open(out) as im:
        assert im.format == "GIF"
        assert im.n_frames == len(frames) >= 3
        size = im.size
    first = render_frame(frames[0], title="t")
    assert size == first.size and size[0] > 400 and size[1] > 200
    assert out.stat().st_size < 5e6


def test_frame_shows_rooms_and_frontier(frames):
    explore = [f for f in frames if f.frontier.any()]
    assert explore, "no frame with a frontier goal"
    img = np.asarray(render_frame(explore[0], title="t"))
    rooms = {int(r) for r in np.unique(explore[0].rooms[explore[0].grid == 0]) if r > 0}
    assert rooms
    for r in rooms:
        c = np.asarray(ROOM_PALETTE[(r - 1) % len(ROOM_PALETTE)], float)
        tint = np.round((1 - ROOM_ALPHA) * 255 + ROOM_ALPHA * c)
        assert _has(img, tint, tol=2) > 100, r
    assert _has(img, FRONTIER_COLOUR, tol=0) > 50


def test_drawing_missing_is_detected(frames):
    """The checks above fail on a frame without rooms and frontier."""
    f = next(f for f in frames if f.frontier.any())
    bare = Frame(
        **{
            **{k: getattr(f, k) for k in f.__dataclass_fields__},
            "rooms": np.zeros_like(f.rooms),
            "frontier": np.zeros_like(f.frontier),
        }
    )
    img = np.asarray(render_frame(bare, title="t"))
    h = img.shape[0]
    mapped = img[30:h, : img.shape[1] - 190]  # the map, without legend swatches
    assert _has(mapped, FRONTIER_COLOUR, tol=0) == 0
    c = np.round((1 - ROOM_ALPHA) * 255 + ROOM_ALPHA * np.asarray(ROOM_PALETTE[0], float))
    assert _has(mapped, c, tol=2) == 0


def test_target_probability_and_robot_drawn(frames):
    last = frames[-1]
    assert last.status == "DONE"
    img = np.asarray(render_frame(last, title="t"))
    assert _has(img[30:], (225, 0, 0), tol=10) > 20  # target ellipse, dot and its probability


def test_a_long_gif_stays_small(frames, tmp_path):
    """50 frames (a 100 s demo at the default frame period) in a few MB (speed: see
    benchmarks/bench_worlds.py)."""
    many = (frames * (50 // len(frames) + 1))[:50]
    write_gif(many, tmp_path / "many.gif")
    assert (tmp_path / "many.gif").stat().st_size < 5e6


def test_empty_frames_raise(tmp_path):
    with pytest.raises(ValueError):
        write_gif([], tmp_path / "x.gif")
