"""Direction-aware NMS, the minimum box side of the labels, and rebuilding trainable weights from an export."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pipeinspect.perception.boxes import nms
from pipeinspect.training.dataset import DatasetConfig, generate


def test_nms_keeps_two_crossing_pipes_and_drops_a_duplicate() -> None:
    # Two pipes crossing in one tile: boxes overlap (IoU ≈ 0.42) but run in different directions.
    boxes = np.array([[52.0, 0.0, 126.0, 256.0], [18.0, 92.0, 152.0, 256.0], [54.0, 2.0, 128.0, 250.0]])
    scores = np.array([0.9, 0.8, 0.7])
    angles = np.array([math.radians(80.0), math.radians(40.0), math.radians(84.0)])
    assert nms(boxes, scores, 0.3).tolist() == [0]  # IoU alone: the second pipe is lost
    assert nms(boxes, scores, 0.3, angles).tolist() == [0, 1]  # the duplicate (index 2) still goes


def test_labels_are_at_least_the_minimum_side() -> None:
    cfg = DatasetConfig(tiles=40, seed=5, track_pings=384)
    boxes = np.concatenate([t.boxes for t in generate(cfg) if len(t.boxes)])
    assert len(boxes) > 5
    w, h = boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1]
    inside = (boxes[:, 0] > 0) & (boxes[:, 2] < 256) & (boxes[:, 1] > 0) & (boxes[:, 3] < 256)
    assert np.all(w[inside] >= cfg.min_box_side_px - 1e-9) and np.all(h[inside] >= cfg.min_box_side_px - 1e-9)


def test_weights_rebuilt_from_an_export_compute_the_same_function(tmp_path: Path) -> None:
    torch = pytest.importorskip("torch")
    import onnxruntime as ort

    from pipeinspect.training.from_onnx import pipenet_from_onnx
    from pipeinspect.training.model import PipeNet
    from pipeinspect.training.train import TrainConfig, export_onnx

    torch.manual_seed(0)
    net = PipeNet(8)
    rng = np.random.default_rng(0)
    x = rng.normal(0.0, 1.0, (8, 1, 64, 64)).astype(np.float32)
    net.train()
    with torch.no_grad():  # non-trivial batch-norm statistics and affine parameters
        for m in net.modules():
            if isinstance(m, torch.nn.BatchNorm2d):
                m.weight.uniform_(0.5, 1.5)
                m.bias.uniform_(-0.2, 0.2)
        for _ in range(3):
            net(torch.from_numpy(x))
    net.eval()
    path = tmp_path / "m.onnx"
    export_onnx(net, path, TrainConfig(width=8, input_size=(64, 64)))
    heat = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"]).run(["heat"], {"tile": x})[0]
    rebuilt = pipenet_from_onnx(path, x, width=8).eval()
    with torch.no_grad():
        mine = torch.sigmoid(rebuilt(torch.from_numpy(x))[:, :1]).numpy()
    assert np.abs(mine - heat).max() < 1e-4
    # In train mode on the calibration batch the batch statistics are the calibrated ones.
    with torch.no_grad():
        train_mode = torch.sigmoid(rebuilt.train()(torch.from_numpy(x))[:, :1]).numpy()
    assert np.abs(train_mode - heat).max() < 1e-3


def test_the_model_files_operating_threshold_is_used_unless_given(tmp_path: Path) -> None:
    import onnx

    from pipeinspect.perception.detector import OnnxDetector, narrow_model_path, randomised_model_path

    assert OnnxDetector(randomised_model_path()).score_threshold == pytest.approx(0.6)
    assert OnnxDetector(randomised_model_path(), score_threshold=0.2).score_threshold == pytest.approx(0.2)
    assert OnnxDetector(narrow_model_path()).score_threshold == pytest.approx(0.3)  # no metadata: 0.3
    model = onnx.load(str(randomised_model_path()))
    for entry in model.metadata_props:
        if entry.key == "score_threshold":
            entry.value = "high"
    bad = tmp_path / "bad.onnx"
    onnx.save(model, str(bad))
    with pytest.raises(ValueError, match="score_threshold must be a number"):
        OnnxDetector(bad)
