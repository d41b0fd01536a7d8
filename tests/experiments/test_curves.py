"""``armtable experiments curve``: a run's validation T against steps, and one-line errors for non-runs."""

from __future__ import annotations

import json

from armtable.cli import main


def _run(tmp_path, points, summary=None):
    run = tmp_path / "run"
    run.mkdir()
    (run / "learning_curve.json").write_text(json.dumps(points))
    if summary is not None:
        (run / "summary.json").write_text(json.dumps(summary))
    return run


def test_a_curve_is_drawn_with_the_teacher_line_and_the_selected_point(tmp_path):
    from PIL import Image

    points = [{"steps": 0, "mean_working_time_s": 5.0, "finished": 1.0, "mean_return": -5.0},
              {"steps": 4096, "mean_working_time_s": 4.8, "finished": 0.5, "mean_return": -40.0}]  # fmt: skip
    summary = {"validation_teacher": {"mean_working_time_s": 5.2, "finished": 1.0}, "best": points[0]}
    run = _run(tmp_path, points, summary)
    assert main(["experiments", "curve", str(run), "--out", str(tmp_path / "c.png")]) == 0
    with Image.open(tmp_path / "c.png") as image:
        assert image.format == "PNG" and image.size[0] > 400


def test_a_folder_that_is_not_a_run_is_a_one_line_error_and_nothing_is_written(tmp_path, capsys):
    assert main(["experiments", "curve", str(tmp_path), "--out", str(tmp_path / "c.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert "learning_curve.json: learning_curve: not readable" in err and "\n" not in err
    assert not (tmp_path / "c.png").exists()
    run = _run(tmp_path, {"steps": 1})
    assert main(["experiments", "curve", str(run), "--out", str(tmp_path / "c.png")]) == 2
    assert "expected a list of points" in capsys.readouterr().err
