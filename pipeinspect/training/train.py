"""Train the detector from scratch and export it to ONNX, reproducibly, in one command.

``pipeinspect detector train`` = generate the synthetic training tiles with the side-scan
simulator (:mod:`pipeinspect.training.dataset`) → train :class:`PipeNet` (CenterNet-style
losses: penalty-reduced focal loss on the centre heat map, L1 on offset, log size and the
streak direction (cos 2θ, sin 2θ)) on robust-normalised tiles →
export ONNX with the metadata :class:`pipeinspect.perception.detector.OnnxDetector` reads.
Everything random comes from ``seed`` (numpy Generator for data order and augmentation,
torch seed for the weights).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray
from torch import Tensor

from pipeinspect.perception.detector import FORMAT_V2, INPUT_NORM
from pipeinspect.perception.tiles import normalise_tile
from pipeinspect.training.labels import LabeledTile
from pipeinspect.training.model import STRIDE, ExportWrapper, PipeNet


@dataclass(frozen=True)
class TrainConfig:
    epochs: int = 16
    batch_size: int = 32
    lr: float = 2e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 150
    width: int = 16
    threads: int = 1  # on a shared, oversubscribed CPU one thread trained 3× faster than two (no barrier stalls)
    seed: int = 0
    input_size: tuple[int, int] = (256, 256)
    size_weight: float = 0.5
    offset_weight: float = 1.0
    orient_weight: float = 0.5


def build_targets(
    boxes_list: Sequence[NDArray[np.float64]], input_size: tuple[int, int], stride: int = STRIDE,
    thetas_list: Sequence[Sequence[float] | None] | None = None,
) -> tuple[NDArray[np.float32], NDArray[np.float32], NDArray[np.float32]]:
    """Heat-map (anisotropic Gaussians at box centres), regression targets and their masks.

    ``reg`` holds dx, dy, log w, log h and, where the box's streak direction θ is known,
    cos 2θ, sin 2θ; ``mask`` channel 0 marks the centre cells, channel 1 those with a θ.
    """
    gh, gw = input_size[0] // stride, input_size[1] // stride
    n = len(boxes_list)
    heat = np.zeros((n, 1, gh, gw), np.float32)
    reg = np.zeros((n, 6, gh, gw), np.float32)
    mask = np.zeros((n, 2, gh, gw), np.float32)
    ys, xs = np.mgrid[0:gh, 0:gw].astype(np.float32)
    for i, boxes in enumerate(boxes_list):
        thetas = thetas_list[i] if thetas_list is not None else None
        for j, (x0, y0, x1, y1) in enumerate(np.asarray(boxes, dtype=float).reshape(-1, 4)):
            w, h = max(x1 - x0, 1.0) / stride, max(y1 - y0, 1.0) / stride
            cx, cy = (x0 + x1) / 2 / stride, (y0 + y1) / 2 / stride
            ix, iy = min(int(cx), gw - 1), min(int(cy), gh - 1)
            sx, sy = max(w / 6.0, 0.5), max(h / 6.0, 0.5)
            g = np.exp(-((xs - ix) ** 2) / (2 * sx * sx) - ((ys - iy) ** 2) / (2 * sy * sy))
            heat[i, 0] = np.maximum(heat[i, 0], g)
            heat[i, 0, iy, ix] = 1.0
            reg[i, :4, iy, ix] = (cx - ix, cy - iy, math.log(w), math.log(h))
            mask[i, 0, iy, ix] = 1.0
            if thetas is not None:
                reg[i, 4:, iy, ix] = (math.cos(2 * thetas[j]), math.sin(2 * thetas[j]))
                mask[i, 1, iy, ix] = 1.0
    return heat, reg, mask


def losses(raw: Tensor, heat_t: Tensor, reg_t: Tensor, mask: Tensor, cfg: TrainConfig) -> dict[str, Tensor]:
    logit = raw[:, :1]
    p = torch.sigmoid(logit).clamp(1e-4, 1 - 1e-4)
    pos = heat_t.eq(1.0).float()
    neg = 1.0 - pos
    pos_loss = torch.log(p) * (1 - p) ** 2 * pos
    neg_loss = torch.log(1 - p) * p**2 * (1 - heat_t) ** 4 * neg
    num = pos.sum().clamp(min=1.0)
    focal = -(pos_loss.sum() + neg_loss.sum()) / num
    off = torch.sigmoid(raw[:, 1:3])
    m = mask[:, :1]
    off_l = (torch.abs(off - reg_t[:, :2]) * m).sum() / num
    size_l = (torch.abs(raw[:, 3:5] - reg_t[:, 2:4]) * m).sum() / num
    mo = mask[:, 1:2]
    orient_l = (torch.abs(raw[:, 5:7] - reg_t[:, 4:6]) * mo).sum() / mo.sum().clamp(min=1.0)
    total = focal + cfg.offset_weight * off_l + cfg.size_weight * size_l + cfg.orient_weight * orient_l
    return {"loss": total, "focal": focal, "offset": off_l, "size": size_l, "orient": orient_l}


def augment(
    img: NDArray[np.uint8], boxes: NDArray[np.float64], rng: np.random.Generator,
    thetas: Sequence[float] | None = None,
) -> tuple[NDArray[np.float32], NDArray[np.float64], list[float] | None]:
    """Valid side-scan augmentations, then the detector's input normalisation.

    Reversed ping order (flying the other way), left-right flip (nadir on the right, as a
    port side shown unmirrored), gain and gamma on the 8-bit tile. A flip turns the streak
    direction θ into −θ (either flip; both: unchanged, modulo π).
    """
    x = img
    b = boxes.copy()
    th = None if thetas is None else [float(t) for t in thetas]
    h, w = img.shape
    if rng.random() < 0.5:
        x = x[::-1]
        if b.size:
            b[:, [1, 3]] = h - b[:, [3, 1]]
        th = None if th is None else [(-t) % math.pi for t in th]
    if rng.random() < 0.5:
        x = x[:, ::-1]
        if b.size:
            b[:, [0, 2]] = w - b[:, [2, 0]]
        th = None if th is None else [(-t) % math.pi for t in th]
    if rng.random() < 0.7:
        gain = float(np.exp(rng.uniform(-0.5, 0.5)))
        gamma = float(np.exp(rng.uniform(-0.35, 0.35)))
        lut = np.clip(255.0 * np.clip(np.arange(256) / 255.0 * gain, 0.0, 1.0) ** gamma, 0, 255).astype(np.uint8)
        x = lut[x]
    return np.ascontiguousarray(normalise_tile(np.ascontiguousarray(x))), b, th


def train(
    tiles: Sequence[LabeledTile], cfg: TrainConfig, log: Callable[[str], None] = print,
    time_budget_s: float | None = None, progress: bool = True, init: Path | None = None,
) -> PipeNet:
    """Train a fresh :class:`PipeNet` on ``tiles``.

    The learning rate warms up, then follows a cosine over the run's progress: the fraction of
    the steps done, or of ``time_budget_s`` spent if that is larger — on a busy machine the
    schedule is compressed into the budget (and the run says so) instead of being cut off
    before the rate has annealed. Without a binding budget the run is a pure function of
    (tiles, cfg).
    """
    torch.manual_seed(cfg.seed)
    torch.set_num_threads(cfg.threads)
    rng = np.random.default_rng(cfg.seed)
    for t in tiles:
        if t.image.shape != cfg.input_size:
            raise ValueError(f"tile {t.name} has shape {t.image.shape}, training expects {cfg.input_size}")
    net = PipeNet(cfg.width)
    if init is not None and init.suffix == ".onnx":  # continue from an export (batch norms restored)
        from pipeinspect.training.from_onnx import pipenet_from_onnx

        calib = np.stack([normalise_tile(tiles[i].image) for i in rng.permutation(len(tiles))[:64]])[:, None]
        net = pipenet_from_onnx(init, calib, cfg.width)
        log(f"initialised from the ONNX export {init}")
    elif init is not None:  # continue from a saved run (its .pt beside the ONNX)
        net.load_state_dict(torch.load(init, map_location="cpu", weights_only=True))
        log(f"initialised from {init}")
    net = net.to(memory_format=torch.channels_last)  # type: ignore[call-overload]
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = max(1, len(tiles) // cfg.batch_size)
    total_steps = steps_per_epoch * cfg.epochs
    warmup = min(cfg.warmup_steps, total_steps // 10 + 1)
    start = time.monotonic()

    def progress_at(step: int) -> float:
        p = step / total_steps
        if time_budget_s is not None:
            p = max(p, (time.monotonic() - start) / time_budget_s)
        return p

    def lr_at(step: int, prog: float) -> float:
        if step < warmup:
            return cfg.lr * (step + 1) / warmup
        return cfg.lr * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * min(prog, 1.0))))

    from tqdm import tqdm

    step = 0
    net.train()
    bar = tqdm(total=total_steps, desc="train", unit="step", mininterval=10.0, disable=not progress)
    done = False
    for epoch in range(cfg.epochs):
        order = rng.permutation(len(tiles))
        sums: dict[str, float] = {}
        k = 0
        for k in range(steps_per_epoch):
            prog = progress_at(step)
            if prog >= 1.0 and step < total_steps:
                log(f"time budget {time_budget_s:.0f} s spent at step {step}/{total_steps} (epoch {epoch + 1}): "
                    "the schedule was compressed into it")
                done = True
                break
            idx = order[k * cfg.batch_size : (k + 1) * cfg.batch_size]
            pairs = [augment(tiles[i].image, tiles[i].boxes, rng, tiles[i].meta.get("box_theta")) for i in idx]
            x = torch.from_numpy(np.stack([p[0] for p in pairs])[:, None]).contiguous(memory_format=torch.channels_last)
            heat, reg, mask = build_targets([p[1] for p in pairs], cfg.input_size, thetas_list=[p[2] for p in pairs])
            for g in opt.param_groups:
                g["lr"] = lr_at(step, prog)
            out = losses(net(x), torch.from_numpy(heat), torch.from_numpy(reg), torch.from_numpy(mask), cfg)
            opt.zero_grad(set_to_none=True)
            out["loss"].backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 2.0)
            opt.step()
            step += 1
            bar.update(1)
            for name, v in out.items():
                sums[name] = sums.get(name, 0.0) + float(v.detach())
        mins = (time.monotonic() - start) / 60
        n_done = max(k + (0 if done else 1), 1)
        log(f"epoch {epoch + 1}/{cfg.epochs} " + " ".join(f"{n} {v / n_done:.3f}" for n, v in sums.items())
            + f"  [{mins:.1f} min]")
        if done:
            break
    bar.close()
    net.eval()
    return net.to(memory_format=torch.contiguous_format)  # type: ignore[call-overload, no-any-return]


def export_onnx(net: PipeNet, path: Path, cfg: TrainConfig, extra: dict[str, object] | None = None) -> None:
    """Write the inference graph with the metadata the runtime needs (format, input size, stride)."""
    import onnx

    path.parent.mkdir(parents=True, exist_ok=True)
    wrapper = ExportWrapper(net).eval()
    dummy = torch.zeros(1, 1, *cfg.input_size)
    dyn = {name: {0: "batch"} for name in ("tile", "heat", "peak", "reg", "orient")}
    torch.onnx.export(
        wrapper, (dummy,), str(path), input_names=["tile"], output_names=["heat", "peak", "reg", "orient"],
        dynamic_axes=dyn, opset_version=17, dynamo=False,
    )
    model = onnx.load(str(path))
    meta = {"format": FORMAT_V2, "input_norm": INPUT_NORM, "input_size": json.dumps(list(cfg.input_size)), "stride": str(STRIDE),
            "train_config": json.dumps(asdict(cfg))}
    for k, v in (extra or {}).items():
        meta[k] = json.dumps(v)
    for k, v in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = k, v
    model.producer_name = "pipeinspect.training"
    onnx.save(model, str(path))


def run_training(
    out: Path, tiles: int = 2400, epochs: int = 26, seed: int = 0, eval_tiles: int = 300,
    time_budget_s: float | None = 40 * 60, log: Callable[[str], None] = print,
    data_dir: Path | None = None, init: Path | None = None, empty_keep: float = 0.5, hard_repeat: int = 2,
    score_threshold: float | None = None,
) -> dict[str, object]:
    """The one command: data → training → ONNX at ``out`` → held-out evaluation; returns the report.

    ``data_dir`` keeps the generated tiles (written once, read back when its config matches);
    the weights are also saved as ``out`` with suffix ``.pt`` so that ``init`` can continue a run.
    Steep crossings fill only a few windows of a leg, so many tiles hold no pipe; ``empty_keep``
    of those (drawn with the seed) are trained on, the rest would mostly cost time.
    """
    from pipeinspect.perception.detector import OnnxDetector
    from pipeinspect.training.dataset import (
        DatasetConfig,
        generate,
        generate_with_bar,
        read_dataset,
        write_dataset,
    )
    from pipeinspect.training.evaluate import evaluate

    t0 = time.monotonic()
    data_cfg = DatasetConfig(tiles=tiles, seed=seed, split="train")
    cfg_text = json.dumps(asdict(data_cfg), sort_keys=True)
    if data_dir is not None and (data_dir / "dataset_config.json").is_file() \
            and (data_dir / "dataset_config.json").read_text() == cfg_text:
        log(f"reading {tiles} training tiles from {data_dir} …")
        data = read_dataset(data_dir)
    else:
        log(f"generating {tiles} training tiles (seed {seed}) …")
        from tqdm import tqdm

        with tqdm(total=tiles, desc="tiles", unit="tile", mininterval=10.0) as bar:
            data = generate(data_cfg, progress=lambda done, _total: bar.update(done - bar.n))
        if data_dir is not None:
            write_dataset(data, data_dir)
            (data_dir / "dataset_config.json").write_text(cfg_text)
    gen_min = (time.monotonic() - t0) / 60
    empty = sum(1 for t in data if len(t.boxes) == 0) / max(len(data), 1)
    keep = np.random.default_rng([seed, 7]).random(len(data)) < empty_keep
    data = [t for t, k in zip(data, keep, strict=True) if len(t.boxes) or k]
    log(f"  {empty:.0%} empty, {gen_min:.1f} min; training on {len(data)} tiles ({empty_keep:.0%} of the empty ones)")
    # Steep crossings fill few windows and deep burial leaves a faint mark: the rare, hard cases
    # are shown ``hard_repeat`` times per epoch (each time with its own augmentation).
    hard = [t for t in data if any(c >= 60.0 for c in t.meta.get("box_crossing_deg", []))
            or any(b >= 0.5 for b in t.meta.get("box_burial", []))]
    data = data + hard * (hard_repeat - 1)
    log(f"  {len(hard)} tiles with a steep crossing or deep burial, shown {hard_repeat}× per epoch")
    cfg = TrainConfig(epochs=epochs, seed=seed)
    budget = None if time_budget_s is None else max(60.0, time_budget_s - (time.monotonic() - t0))
    net = train(data, cfg, log=log, time_budget_s=budget, init=init)
    train_min = (time.monotonic() - t0) / 60
    out.parent.mkdir(parents=True, exist_ok=True)
    torch.save(net.state_dict(), out.with_suffix(".pt"))
    extra: dict[str, object] = {"dataset": asdict(data_cfg), "train_minutes": round(train_min, 2)}
    if score_threshold is not None:  # the operating point OnnxDetector uses unless told otherwise
        extra["score_threshold"] = score_threshold
    export_onnx(net, out, cfg, extra=extra)
    log(f"exported {out} ({out.stat().st_size / 1e6:.2f} MB) after {train_min:.1f} min")
    report: dict[str, object] = {"train_minutes": round(train_min, 2), "generate_minutes": round(gen_min, 2),
                                 "tiles": tiles, "trained_tiles": len(data), "empty_fraction": round(empty, 3),
                                 "seed": seed, "epochs": epochs, "hard_repeat": hard_repeat}
    if eval_tiles > 0:
        held = generate_with_bar(DatasetConfig(tiles=eval_tiles, seed=seed + 1000, split="test"), "held-out tiles")
        res = evaluate(OnnxDetector(out, threads=1, score_threshold=0.05), held)
        report["held_out"] = res.as_dict()
        log(f"held-out (seed {seed + 1000}, test textures): {res.as_dict()}")
    out.with_suffix(".train.json").write_text(json.dumps(report, indent=2) + "\n")
    return report
