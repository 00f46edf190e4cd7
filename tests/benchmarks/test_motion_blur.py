"""``benchmarks/motion_blur.py``: its blur kernel against the closed form, its errors on bad input."""

import numpy as np
import pytest

from tests.benchmarks import load_benchmark


def _module():
    return load_benchmark("motion_blur")


@pytest.mark.parametrize("length,deg", [(2.0, 0.0), (3.0, 90.0), (4.0, 45.0), (5.0, 30.0)])
def test_the_kernel_is_a_line_of_its_length_and_direction(length, deg):
    """Normalised; its mean at the centre; its spread along the line a uniform segment's of that length
    (``L / sqrt(12)``) within 0.2 px (the samples are rounded to pixels), and none across it beyond rounding."""
    k = _module().motion_kernel(length, np.radians(deg))
    n = k.shape[0]
    assert k.shape == (n, n) and n % 2 == 1 and n >= length
    assert k.sum() == pytest.approx(1.0)
    ys, xs = np.mgrid[:n, :n] - (n - 1) / 2
    d = np.array([np.cos(np.radians(deg)), np.sin(np.radians(deg))])
    along, across = xs * d[0] + ys * d[1], -xs * d[1] + ys * d[0]
    assert (k * xs).sum() == pytest.approx(0.0, abs=1e-6) and (k * ys).sum() == pytest.approx(0.0, abs=1e-6)
    assert abs(np.sqrt((k * along ** 2).sum()) - length / np.sqrt(12.0)) < 0.2
    assert np.sqrt((k * across ** 2).sum()) < 0.45


def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys):
    mod = _module()
    assert mod.main([str(tmp_path)]) == 2
    assert "no labels.jsonl" in capsys.readouterr().err
    assert mod.main([str(tmp_path), "--lengths", "1,x"]) == 2
    assert "--lengths" in capsys.readouterr().err
