"""The closed loop: truth mode lands in >= 4 of 5 seeds; the rendered mode runs end to end; the stages alone."""

import json

import numpy as np
import pytest

pytest.importorskip("filterpy")
pytest.importorskip("osqp")

from crossdet.cli import main  # noqa: E402
from crossdet.fly import FlyConfig, fly  # noqa: E402
from crossdet.fly.estimator import CarEstimator  # noqa: E402
from crossdet.fly.track import Figure8  # noqa: E402
from crossdet.fly.tracker import AxisMPC  # noqa: E402


def test_truth_mode_lands(tmp_path):
    results = [fly(FlyConfig(seed=s)) for s in range(5)]
    landed = [r for r in results if r.landed]
    assert len(landed) >= 4
    assert all(r.error_m <= 0.3 for r in landed)
    assert np.median([r.time_s for r in landed]) <= 60


def test_cli_json_and_outputs(tmp_path, capsys):
    assert main(["fly", "--seed", "2", "--out", str(tmp_path / "f"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert {"landed", "time_s", "error_m", "seed"} <= set(s) and s["seed"] == 2
    lines = (tmp_path / "f" / "log.jsonl").read_text().splitlines()
    assert len(lines) > 10 and "mode" in json.loads(lines[0])
    assert (tmp_path / "f" / "tracks.png").exists()


@pytest.mark.render
def test_rendered_mode_end_to_end():
    pytest.importorskip("render")
    r = fly(FlyConfig(seed=1, detector="render"))  # a short flight (about 7 s simulated)
    assert r.landed and r.error_m <= 0.3 and r.detections > 20


def test_figure8_geometry():
    t = Figure8()
    # two 20 m circles 55 m apart: the track's east- and west-most points are at +-47.5 m
    xs = t.points[:, 0]
    assert xs.max() == pytest.approx(47.5, abs=0.05) and xs.min() == pytest.approx(-47.5, abs=0.05)
    arc = 2 * (2 * np.pi * 20 * (273.2 / 360)) + 4 * np.sqrt(27.5**2 - 20**2)
    assert t.length == pytest.approx(arc, rel=0.01)
    assert np.linalg.norm(t.point(0.0)) < 0.1  # the crossing is at the arena centre


def test_ukf_tracks_a_turning_car():
    rng = np.random.default_rng(0)
    est = CarEstimator(0.1)
    v, K, phi, p = 4.0, 1 / 20, 0.3, np.zeros(2)
    for k in range(200):
        p = p + v * np.array([np.cos(phi), np.sin(phi)]) * 0.1
        phi += K * v * 0.1
        est.predict()
        est.update(p + rng.normal(0, 0.05, 2), np.eye(2) * 0.05**2, k * 0.1)
    assert np.linalg.norm(est.position - p) < 0.1
    assert est.ukf.x[3] == pytest.approx(v, rel=0.05) and est.ukf.x[4] == pytest.approx(K, rel=0.2)


def test_mpc_respects_limits():
    mpc = AxisMPC(horizon=20, dt=0.2, v_max=2.0, a_max=1.0, j_max=5.0)
    x = np.zeros(3)
    vs = []
    for _ in range(100):
        j = mpc.solve(x, np.full(20, 50.0), np.zeros(20))
        for _ in range(10):
            x = x + 0.01 * np.array([x[1], x[2], j])
        vs.append(x[1])
    assert max(vs) <= 2.0 * 1.05 and max(vs) > 1.8  # runs at, not beyond, the speed limit
    with pytest.raises(ValueError):
        fly(FlyConfig(detector="magic"))


def test_ukf_recovers_from_a_stale_start_and_a_wrong_heading():
    """A first sighting long ago (stale) and then the car driving the other way: the filter re-initialises
    and turns its heading round instead of sticking at zero speed."""
    rng = np.random.default_rng(1)
    est = CarEstimator(0.1)
    est.update(np.array([0.0, 0.0]), np.eye(2) * 0.05**2, 0.0)  # a single early sighting
    p, v, phi = np.array([-10.0, -10.0]), 4.0, np.pi / 4  # coming back towards the old sighting
    for k in range(120):
        t = 30.0 + k * 0.1
        p = p + v * np.array([np.cos(phi), np.sin(phi)]) * 0.1
        est.predict()
        est.update(p + rng.normal(0, 0.05, 2), np.eye(2) * 0.05**2, t)
    assert est.ukf.x[3] == pytest.approx(v, rel=0.05)
    assert np.cos(est.ukf.x[2] - phi) > 0.99
