"""The detector on real photos (CMU MBZIRC dev split, perspective, uncalibrated): recall bar asserted."""

import cv2
import pytest

import crossdet
from crossdet.cmu import cmu_correct, read_cmu

from tests.helpers import CMU_DATA

pytestmark = pytest.mark.skipif(not CMU_DATA.exists(), reason=f"real photos not found at {CMU_DATA}")


@pytest.fixture(scope="module")
def results():
    det = crossdet.Detector(None)
    out = []
    for s in read_cmu(CMU_DATA):
        img = cv2.imread(str(s.image), cv2.IMREAD_GRAYSCALE)
        out.append((s, det.detect(img)))
    return out


def test_recall_on_positives(results):
    pos = [(s, f) for s, f in results if s.has_target]
    assert len(pos) > 300
    hits = sum(any(cmu_correct(d.center, s) for d in f) for s, f in pos)
    recall = hits / len(pos)
    assert recall >= 0.95, f"recall {recall:.3f}"


def test_no_detection_on_negatives(results):
    neg = [f for s, f in results if not s.has_target]
    assert len(neg) >= 40
    assert sum(bool(f) for f in neg) == 0


def test_best_detection_is_the_target(results):
    pos = [(s, f) for s, f in results if s.has_target and f]
    right = sum(cmu_correct(f[0].center, s) for s, f in pos)
    assert right / len(pos) >= 0.98
