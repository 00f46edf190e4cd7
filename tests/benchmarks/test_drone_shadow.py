"""``benchmarks/drone_shadow.py``: the drawn hexacopter's silhouette against its closed-form geometry, its errors
on bad input."""

import numpy as np
import pytest

from tests.benchmarks import load_benchmark


def _module():
    return load_benchmark("drone_shadow")


@pytest.mark.parametrize("size,turn", [(100.0, 0.0), (160.0, 0.4)])
def test_the_shadow_is_a_hexacopter_of_its_size(size, turn):
    """Covered: the body's centre and the six rotors' centres (0.45 of the size out, 60 degrees apart from
    ``turn``); uncovered: the points between two rotors at the rotors' distance, and everything beyond the rotors'
    tips (0.55 of the size out, plus the blur)."""
    m = _module().drone_shadow((400, 400), (200.0, 200.0), size, turn)
    assert m.max() <= 1.0 + 1e-6 and m.min() >= 0.0
    assert m[200, 200] > 0.95
    for k in range(6):
        a = turn + k * np.pi / 3
        x, y = 200 + 0.45 * size * np.cos(a), 200 + 0.45 * size * np.sin(a)
        assert m[int(round(y)), int(round(x))] > 0.95
        b = a + np.pi / 6
        x, y = 200 + 0.45 * size * np.cos(b), 200 + 0.45 * size * np.sin(b)
        assert m[int(round(y)), int(round(x))] < 0.05
    yy, xx = np.mgrid[:400, :400]
    far = np.hypot(xx - 200, yy - 200) > 0.55 * size + 3
    assert m[far].max() < 0.05


def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys):
    mod = _module()
    assert mod.main([str(tmp_path)]) == 2
    assert "no labels.jsonl" in capsys.readouterr().err
    assert mod.main([str(tmp_path), "--depths", "0.5,x"]) == 2
    assert "--depths" in capsys.readouterr().err
    assert mod.main([str(tmp_path), "--depths", "1.5"]) == 2
    assert "[0, 1)" in capsys.readouterr().err
