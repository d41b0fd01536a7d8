"""Rendering: rgb_array pictures, human mode under Agg, and GIFs of whole solutions."""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest
from PIL import Image

from armtable.envs.generator import FixedInstanceGenerator
from armtable.envs.goal_ordering import GoalOrderingEnv
from armtable.envs.table_angle import TableAngleEnv
from armtable.envs.viewer import CellViewer, animate_solution, solution_frames
from armtable.planners.search import move_cost


@pytest.fixture(scope="module")
def viewer() -> CellViewer:
    return CellViewer(width=160, height=120, dpi=40)


@pytest.fixture(scope="module")
def cycle(dm_case, viewer):
    """A finished greedy episode of the DM case: its pictures and its solution."""
    env = GoalOrderingEnv(generator=FixedInstanceGenerator([dm_case.instance]), render_mode="rgb_array", viewer=viewer)
    obs, info = env.reset(seed=0)
    pictures = [env.render()]
    done = False
    while not done:
        action = int(np.argmax(np.where(info["action_mask"], -obs["move_time"], -np.inf)))
        obs, _, done, _, info = env.step(action)
        pictures.append(env.render())
    assert "solution" in info
    return pictures, info["solution"]


def test_rgb_array_is_a_picture_of_the_cell(cycle):
    pictures, _ = cycle
    for picture in pictures:
        assert picture.shape == (120, 160, 3) and picture.dtype == np.uint8
        assert picture.std() > 5 and len(np.unique(picture.reshape(-1, 3), axis=0)) > 20
    # The arm and table move, and goals change colour: consecutive pictures differ.
    assert all(np.any(a != b) for a, b in itertools.pairwise(pictures))


def test_human_mode_draws_without_blocking(dm_case, viewer):
    env = TableAngleEnv(generator=FixedInstanceGenerator([dm_case.instance]), render_mode="human", viewer=viewer)
    env.reset(seed=0)  # renders by itself in human mode
    assert env.render() is None
    env.close()
    env.close()  # closing twice is fine


def test_render_without_mode_warns(dm_case):
    env = GoalOrderingEnv(generator=FixedInstanceGenerator([dm_case.instance]))
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render mode"):
        assert env.render() is None


def test_solution_frames_follow_the_path(dm_case, cycle):
    _, solution = cycle
    path = np.array(solution["path"])
    frames = solution_frames(dm_case.instance, solution, step=0.1)
    times = move_cost(path[:-1], path[1:], dm_case.instance.cell.max_speed)
    assert len(frames) == sum(max(1, int(np.ceil(t / 0.1 - 1e-9))) for t in times) + 1
    np.testing.assert_allclose(frames[0][0], path[0])
    np.testing.assert_allclose(frames[-1][0], path[-1])
    assert frames[-1][1].all() and not frames[0][1].any()
    assert frames[-1][3] == pytest.approx(solution["working_time_s"])
    clock = [f[3] for f in frames]
    assert np.all(np.diff(clock) > 0)
    with pytest.raises(ValueError):
        solution_frames(dm_case.instance, {"path": [[0.0] * 7]}, step=0.1)


def test_animate_solution_writes_a_gif_atomically(dm_case, cycle, viewer, tmp_path):
    _, solution = cycle
    out = tmp_path / "sub" / "cycle.gif"
    written = animate_solution(dm_case.instance, json.loads(json.dumps(solution)), out, fps=5, step=0.4, viewer=viewer)
    assert written == out and out.exists()
    expected = len(solution_frames(dm_case.instance, solution, step=0.4))
    with Image.open(out) as gif:
        assert gif.format == "GIF" and gif.size == (160, 120)
        assert gif.n_frames == expected > 1
    assert [p.name for p in out.parent.iterdir()] == ["cycle.gif"]  # no temporary file left
    bad = tmp_path / "bad.gif"
    with pytest.raises(ValueError):
        animate_solution(dm_case.instance, {"order": []}, bad, viewer=viewer)
    assert not bad.exists() and list(tmp_path.glob(".bad.gif*")) == []
