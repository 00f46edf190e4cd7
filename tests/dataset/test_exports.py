"""Exports read by the tools' own readers: pycocotools for COCO, the Ultralytics layout rules for YOLO."""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

import fisheye
from crossdet.dataset.export import CENTER_SIGMA, export_coco, export_yolo, pattern_box


def _dataset(tmp_path):
    """A small dataset with the cases that matter: a whole ring, a ring cut by the border with its centre in view,
    one with its centre off the frame, and a frame without the pattern (labels as the renderer writes them)."""
    ds = tmp_path / "ds"
    (ds / "images").mkdir(parents=True)
    fisheye.save_camera(fisheye.default_camera(), ds / "camera.yaml")
    recs = [
        {"center_px": [300.0, 200.0], "ring_outer_ellipse": {"center": [300.0, 200.0], "axes": [60.0, 40.0],
                                                            "angle_deg": 30.0}, "in_view": "full", "has_pattern": True},
        {"center_px": [740.0, 100.0], "ring_outer_ellipse": {"center": [740.0, 100.0], "axes": [80.0, 80.0],
                                                            "angle_deg": 0.0}, "in_view": "partial", "has_pattern": True},
        {"center_px": None, "ring_outer_ellipse": {"center": [20.0, 490.0], "axes": [90.0, 70.0], "angle_deg": 10.0},
         "in_view": "partial", "has_pattern": True},
        {"center_px": None, "ring_outer_ellipse": None, "in_view": "none", "has_pattern": False},
    ]
    lines = []
    for i, r in enumerate(recs):
        name = f"images/{i:06d}.png"
        cv2.imwrite(str(ds / name), np.full((480, 752), 100 + i, np.uint8))
        lines.append(json.dumps({"index": i, "image": name, "height_above_board_m": 5.0, **r}))
    (ds / "labels.jsonl").write_text("\n".join(lines) + "\n")
    return ds, recs


def test_coco_export_loads_and_evaluates_with_pycocotools(tmp_path):
    """pycocotools loads the export; keypoint evaluation with the file's own sigmas, of the ground truth against
    itself, gives AP 1; the cut ring whose centre is off the frame has a box and an invisible keypoint."""
    coco_mod = pytest.importorskip("pycocotools.coco")
    from pycocotools.cocoeval import COCOeval

    ds, recs = _dataset(tmp_path)
    path = export_coco(ds)
    gt = coco_mod.COCO(str(path))
    assert sorted(gt.getImgIds()) == [0, 1, 2, 3] and len(gt.getAnnIds()) == 3
    cat = gt.loadCats(1)[0]
    assert cat["keypoints"] == ["center"] and cat["sigmas"] == [CENTER_SIGMA]
    off = gt.loadAnns(gt.getAnnIds(imgIds=[2]))[0]
    assert off["keypoints"] == [0.0, 0.0, 0] and off["num_keypoints"] == 0
    dets = [{"image_id": a["image_id"], "category_id": 1, "keypoints": a["keypoints"], "score": 1.0,
             "bbox": a["bbox"]} for a in gt.loadAnns(gt.getAnnIds()) if a["num_keypoints"]]
    E = COCOeval(gt, gt.loadRes(dets), "keypoints")
    E.params.kpt_oks_sigmas = np.array(cat["sigmas"])
    E.evaluate()
    E.accumulate()
    E.summarize()
    assert E.stats[0] == pytest.approx(1.0)


def test_yolo_export_is_the_ultralytics_layout_with_the_coco_box(tmp_path):
    """``images/{train,val}`` beside ``labels/{train,val}`` (Ultralytics finds a label by replacing ``/images/``
    with ``/labels/`` in the image path), ``data.yaml`` with the splits and the class name; each box is the COCO
    export's box, clipped to the image; with ``pose`` the centre follows as ``u v visibility``."""
    ds, recs = _dataset(tmp_path)
    coco = json.loads(export_coco(ds).read_text())
    boxes = {a["image_id"]: a["bbox"] for a in coco["annotations"]}
    data_yaml = export_yolo(ds, tmp_path / "yolo", val_fraction=0.5, pose=True)
    data = yaml.safe_load(data_yaml.read_text())
    root = Path(data["path"])
    assert data["names"] == {0: "landing_pattern"} and data["kpt_shape"] == [1, 3]
    W, H = 752, 480
    images = sorted(root.glob("images/*/*.png"))
    assert len(images) == 4 and {p.parent.name for p in images} == {"train", "val"}
    for img in images:
        i = int(img.stem)
        assert cv2.imread(str(img), 0)[0, 0] == 100 + i  # the dataset's own image
        label = Path(str(img).replace("/images/", "/labels/")).with_suffix(".txt")
        rows = [r.split() for r in label.read_text().splitlines()]
        if i not in boxes:
            assert rows == []
            continue
        (c, cx, cy, w, h, u, v, vis), = rows
        x, y, bw, bh = boxes[i]
        assert c == "0"
        np.testing.assert_allclose([float(cx) * W, float(cy) * H, float(w) * W, float(h) * H],
                                   [x + bw / 2, y + bh / 2, bw, bh], atol=1e-3)
        assert 0 <= x and x + bw <= W and 0 <= y and y + bh <= H
        want = recs[i]["center_px"]
        assert int(vis) == (2 if want else 0)
        if want:
            np.testing.assert_allclose([float(u) * W, float(v) * H], want, atol=1e-3)
    assert pattern_box(recs[2], W, H)[0] == 0.0  # the box of the ring cut at the left edge starts at the edge
    with pytest.raises(ValueError, match="not empty"):
        (tmp_path / "mine").mkdir()
        (tmp_path / "mine" / "notes.txt").write_text("x")
        export_yolo(ds, tmp_path / "mine")
