"""Tuning and held-out seeds: every built-in spec has a frozen held-out seed, ``--split`` renders it."""

import json

import pytest

from crossdet.cli import main
from crossdet.dataset.spec import load_spec, spec_names
from tests.cli.test_cli_errors import _one_line_exit_2, _spec


@pytest.mark.parametrize("name", spec_names())
def test_every_built_in_spec_has_a_held_out_seed_other_than_its_tuning_seed(name):
    spec = load_spec(name)
    assert spec.split_seed("tuning") == spec.seed
    assert isinstance(spec.held_out_seed, int) and spec.split_seed("held-out") == spec.held_out_seed != spec.seed
    assert spec.to_dict()["held_out_seed"] == spec.held_out_seed


def test_the_held_out_seeds_are_the_documented_ones():
    """The held-out seeds measured before they were written into the specs (docs/results.md) stay frozen."""
    assert {n: load_spec(n).held_out_seed for n in ("default", "negatives", "partial", "low-altitude", "far")} == \
        {"default": 41, "negatives": 19, "partial": 9, "low-altitude": 6, "far": 6}


@pytest.mark.parametrize("text, words", [
    ("count = 4\nseed = 3\nheld_out_seed = 3\n", ["held_out_seed", "other than seed"]),
    ("count = 4\nheld_out_seed = -1\n", ["held_out_seed"]),
    ('count = 4\nheld_out_seed = "7"\n', ["held_out_seed"]),
])
def test_a_bad_held_out_seed_is_one_line(tmp_path, capsys, text, words):
    _one_line_exit_2(capsys, ["dataset", "generate", _spec(tmp_path, text), "--out", str(tmp_path / "o")], *words)
    assert not (tmp_path / "o").exists()


def test_a_spec_without_a_held_out_seed_says_so(tmp_path, capsys):
    spec = load_spec(_spec(tmp_path, "count = 2\nseed = 5\n"))
    assert spec.held_out_seed is None and "held_out_seed" not in spec.to_dict()
    with pytest.raises(ValueError, match="no held_out_seed"):
        spec.split_seed("held-out")
    with pytest.raises(ValueError, match="split"):
        spec.split_seed("test")


@pytest.mark.render
def test_split_held_out_renders_the_held_out_seed(tmp_path):
    out = tmp_path / "held"
    assert main(["dataset", "generate", "default", "--count", "2", "--split", "held-out", "--out", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["seed"] == 41 and manifest["spec"]["held_out_seed"] == 41
    tuning = tmp_path / "tuning"
    assert main(["dataset", "generate", "default", "--count", "2", "--out", str(tuning)]) == 0
    assert json.loads((tuning / "manifest.json").read_text())["seed"] == 0
    assert (out / "images" / "000000.png").read_bytes() != (tuning / "images" / "000000.png").read_bytes()
