"""Every bad input to the command line ends in one line on stderr naming the file, line or field, and exit code 2."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from crossdet.cli import main
from tests.helpers import ROOT

SPECS = ROOT / "datasets" / "specs"


def _one_line_exit_2(capsys, argv, *words):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, err
    assert len(err) == 1 and err[0].startswith("crossdet: error: "), err
    for w in words:
        assert w in err[0], (w, err[0])
    return err[0]


def _spec(tmp_path, text, name="bad.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize("text, words", [
    ('count = 4\n[params]\nheight_above_board_m = {uniform = [nan, 5]}\n', ["params.height_above_board_m", "finite"]),
    ('count = 4\nparams = 5\n', ["[params]", "table"]),
    ('count = 4\n[params]\nheight_above_board_m = {grid = [4.0, 5.0, -3.0]}\n', ["sample 2"]),
    ('count = 0\n', ["count"]),
])
def test_bad_specs_are_refused_before_any_folder_is_made(tmp_path, capsys, text, words):
    """``uniform = [nan, 5]`` (an OverflowError inside numpy), ``params = 5`` (an AttributeError), a grid value that
    only a later sample draws, a count of 0: one line naming the spec and the key, and no ``--out`` folder."""
    spec = _spec(tmp_path, text)
    out = tmp_path / "out"
    _one_line_exit_2(capsys, ["dataset", "generate", spec, "--out", str(out)], "bad.toml", *words)
    assert not out.exists()


@pytest.mark.render
@pytest.mark.parametrize("count", ["0", "-1"])
def test_counts_below_one_are_errors(tmp_path, capsys, count):
    out = tmp_path / "out"
    _one_line_exit_2(capsys, ["dataset", "generate", str(SPECS / "default.toml"), "--out", str(out), "--count", count],
                     "count")
    assert not (out / "manifest.json").exists()


@pytest.mark.render
def test_out_on_a_folder_that_is_not_a_dataset_is_refused_and_left_untouched(tmp_path, capsys):
    """``--out`` on the user's own non-empty folder: nothing in it is overwritten."""
    out = tmp_path / "mine"
    (out / "images").mkdir(parents=True)
    (out / "camera.yaml").write_text("my own camera\n")
    (out / "images" / "000000.png").write_bytes(b"my own picture")
    _one_line_exit_2(capsys, ["dataset", "generate", str(SPECS / "default.toml"), "--out", str(out), "--count", "2"],
                     str(out), "not empty")
    assert (out / "camera.yaml").read_text() == "my own camera\n"
    assert (out / "images" / "000000.png").read_bytes() == b"my own picture"


@pytest.mark.render
def test_resume_with_another_seed_or_spec_is_refused(tmp_path, capsys):
    render = pytest.importorskip("render")
    try:
        render.check_rendering()
    except render.RenderUnavailable as exc:
        pytest.skip(str(exc))
    out = tmp_path / "set"
    assert main(["dataset", "generate", str(SPECS / "default.toml"), "--out", str(out), "--count", "2",
                 "--seed", "3"]) == 0
    capsys.readouterr()
    before = (out / "labels.jsonl").read_bytes()
    _one_line_exit_2(capsys, ["dataset", "generate", str(SPECS / "default.toml"), "--out", str(out), "--count", "2",
                              "--seed", "4", "--resume"], "manifest.json", "seed")
    _one_line_exit_2(capsys, ["dataset", "generate", str(SPECS / "far.toml"), "--out", str(out), "--count", "2",
                              "--seed", "3", "--resume"], "manifest.json", "spec")
    assert (out / "labels.jsonl").read_bytes() == before


def test_a_missing_extra_is_reported_before_any_folder_is_made(tmp_path, capsys, monkeypatch):
    """Without the render extra (its modules hidden from the import system), ``dataset generate`` says which extra
    to install and makes no folder, so that the retry after installing it is not refused."""
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "pyrender" else real(name, *a))
    out = tmp_path / "out"
    _one_line_exit_2(capsys, ["dataset", "generate", str(SPECS / "default.toml"), "--out", str(out), "--count", "2"],
                     "crossdet[render]")
    assert not out.exists()


def test_detect_reports_a_bad_file_and_goes_on(tmp_path, capsys):
    """A folder, a file that is not an image and a missing file among good frames: each is one line on stderr,
    the good frames are all processed, and the exit code is 2 at the end."""
    good = tmp_path / "good.png"
    cv2.imwrite(str(good), np.full((480, 752), 128, np.uint8))
    text = tmp_path / "notes.png"
    text.write_text("not a picture")
    folder = tmp_path / "folder.png"
    folder.mkdir()
    argv = ["detect", str(good), str(text), str(folder), str(tmp_path / "gone.png"), str(good)]
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2
    assert [json.loads(line)["image"] for line in out.splitlines()] == [str(good), str(good)]
    lines = err.strip().splitlines()
    assert len(lines) == 4
    for name, line in zip(("notes.png", "folder.png", "gone.png"), lines):
        assert name in line and line.startswith("crossdet: error: ")
    assert "2 of 5 images" not in lines[-1] and "3 of 5 images" in lines[-1]


def test_draw_and_report_on_an_existing_file(tmp_path, capsys):
    img = tmp_path / "f.png"
    cv2.imwrite(str(img), np.full((480, 752), 128, np.uint8))
    taken = tmp_path / "taken"
    taken.write_text("x")
    _one_line_exit_2(capsys, ["detect", str(img), "--draw", str(taken)], "--draw", "taken")
    ds = tmp_path / "ds"
    ds.mkdir()
    _one_line_exit_2(capsys, ["eval", str(ds), "--report", str(taken)], "--report", "taken")


def _dataset(tmp_path, lines):
    ds = tmp_path / "ds"
    (ds / "images").mkdir(parents=True)
    cv2.imwrite(str(ds / "images" / "000000.png"), np.full((480, 752), 128, np.uint8))
    import fisheye

    fisheye.save_camera(fisheye.default_camera(), ds / "camera.yaml")
    (ds / "labels.jsonl").write_text(lines)
    return ds


GOOD = '{"index": 0, "image": "images/000000.png", "has_pattern": false, "height_above_board_m": 5.0, ' \
       '"sun_elevation_deg": 40.0}\n'


@pytest.mark.parametrize("lines, words", [
    (GOOD + '{"index": 1, "ima\n', ["labels.jsonl", "line 2", "torn"]),
    (GOOD + '\n' + GOOD, ["labels.jsonl", "line 2", "blank"]),
    (GOOD.replace('"image": "images/000000.png", ', ""), ["labels.jsonl", "line 1", "'image'"]),
    (GOOD.replace("images/000000.png", "/etc/hostname"), ["labels.jsonl", "line 1", "outside"]),
    (GOOD.replace("images/000000.png", "../../etc/hostname"), ["labels.jsonl", "line 1", "outside"]),
])
def test_eval_names_the_file_and_line_of_a_bad_label(tmp_path, capsys, lines, words):
    """A torn line, a blank line, a label without its ``image`` (a KeyError), an image outside the dataset."""
    ds = _dataset(tmp_path, lines)
    _one_line_exit_2(capsys, ["eval", str(ds)], *words)


def test_a_nonsense_camera_file_is_one_line(tmp_path, capsys):
    cam = tmp_path / "cam.yaml"
    cam.write_text(yaml.safe_dump({"image_width": 752, "image_height": 480, "distortion_model": "equidistant",
                                   "camera_matrix": {"rows": 3, "cols": 3, "data": [180, 0, 376, 0, 180, 240, 1, 2, 0]},
                                   "distortion_coefficients": {"rows": 1, "cols": 4, "data": [0, 0, 0, 0]}}))
    img = tmp_path / "f.png"
    cv2.imwrite(str(img), np.full((480, 752), 128, np.uint8))
    _one_line_exit_2(capsys, ["detect", str(img), "--camera", str(cam)], "cam.yaml", "last row")
    _one_line_exit_2(capsys, ["detect", str(img), "--camera", str(cam), "--camera-name", "cam1"], "cam.yaml")


def test_an_unexpected_error_class_is_still_one_line(tmp_path, capsys, monkeypatch):
    """Any exception class (here a RuntimeError from deep inside, with a newline) is one line and exit 2."""
    import crossdet.evaluate

    def boom(*a, **k):
        raise RuntimeError("the kernel\nsaid no")

    monkeypatch.setattr(crossdet.evaluate, "evaluate", boom)
    ds = tmp_path / "ds"
    ds.mkdir()
    line = _one_line_exit_2(capsys, ["eval", str(ds)], "RuntimeError", "said no")
    assert "Traceback" not in line


@pytest.mark.render
def test_resume_renders_a_truncated_image_again(tmp_path, capsys):
    """An image cut short under its final name (a disk that filled, a copy that stopped) is not taken as finished
    by ``--resume``: it is rendered again, and the set is byte-identical to one made in one go."""
    render = pytest.importorskip("render")
    try:
        render.check_rendering()
    except render.RenderUnavailable as exc:
        pytest.skip(str(exc))
    argv = ["dataset", "generate", str(SPECS / "default.toml"), "--count", "3", "--seed", "5"]
    assert main(argv + ["--out", str(tmp_path / "ref")]) == 0
    assert main(argv + ["--out", str(tmp_path / "cut")]) == 0
    img = tmp_path / "cut" / "images" / "000001.png"
    img.write_bytes(img.read_bytes()[:-12])  # the PNG's end chunk is gone
    assert main(argv + ["--out", str(tmp_path / "cut"), "--resume"]) == 0
    for name in ("000000.png", "000001.png", "000002.png"):
        assert (tmp_path / "cut" / "images" / name).read_bytes() == (tmp_path / "ref" / "images" / name).read_bytes()
    assert (tmp_path / "cut" / "labels.jsonl").read_bytes() == (tmp_path / "ref" / "labels.jsonl").read_bytes()


def test_built_in_specs_load_by_name_from_anywhere_and_ship_in_the_wheel(tmp_path, monkeypatch):
    """``load_spec("default")`` from a folder without the clone's ``datasets/`` gives the spec the file gives; the
    package data that setuptools puts in the wheel (``pyproject.toml``) matches every built-in spec; a name that
    is not built in lists the ones that are."""
    from crossdet.dataset.spec import SPECS_DIR, load_spec, spec_names, tomllib

    root = ROOT
    monkeypatch.chdir(tmp_path)
    assert spec_names() == sorted(p.stem for p in (root / "datasets" / "specs").glob("*.toml"))
    for name in spec_names():
        assert load_spec(name).to_dict() == load_spec(root / "datasets" / "specs" / f"{name}.toml").to_dict()
    data = tomllib.loads((root / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]
    pkg = root / "crossdet" / "dataset"
    assert SPECS_DIR.resolve() == (pkg / "specs").resolve()
    shipped = sorted({p.stem for pattern in data["crossdet.dataset"] for p in pkg.glob(pattern)})
    assert shipped == spec_names()
    with pytest.raises(FileNotFoundError, match="default, "):
        load_spec("no-such-spec")
    with pytest.raises(FileNotFoundError):
        load_spec("../specs/default")  # names are names, not paths into the package
