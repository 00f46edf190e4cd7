"""The compiled kernels give, call for call, the bytes the numba kernels they replace gave (``kernel_calls``).

"outputs differ" is a kernel that changed. "recorded inputs not seen" with no output differing upstream means the
frames reach the kernels differently: a kernel upstream changed, or OpenCV or numpy (the record was made with
opencv-python-headless 5.1 and numpy 2.4) gives other contours or thresholds. The record is made and checked with
numpy at one SIMD level (``kernel_calls.NUMPY_ENV``), since numpy's AVX-512 loops round its lens tables differently.
"""

import gzip
import json

import pytest

from tests.detector.kernel_calls import GOLDEN, KERNELS, record_at_the_record_level
from tests.helpers import CMU_DATA

pytestmark = pytest.mark.skipif(not CMU_DATA.exists(), reason=f"the record includes real photos, not found at {CMU_DATA}")


def test_every_kernel_call_matches_the_record(tmp_path):
    with gzip.open(GOLDEN, "rt") as f:
        golden = json.load(f)
    out = tmp_path / "calls.json"
    if not record_at_the_record_level(out):
        pytest.skip("numpy cannot run at the record's SIMD level (x86-64-v3) on this machine (not an x86-64-v3 CPU)")
    now = json.loads(out.read_text())
    assert sorted(golden) == sorted(f"{m}.{n}" for m, ns in KERNELS.items() for n in ns)
    report = []
    for name, calls in sorted(golden.items()):
        got = now.get(name, {})
        differ = sum(got[k] != v for k, v in calls.items() if k in got)
        unseen = sum(k not in got for k in calls)
        new = sum(k not in calls for k in got)
        if differ or unseen or new:
            report.append(f"{name}: {differ} outputs differ, {unseen} recorded inputs not seen, {new} new inputs"
                          f" (of {len(calls)})")
    assert not report, "\n".join(report)
