"""``pipeinspect detector train|eval``: train the shipped detector, evaluate any detector."""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any, Literal

from pipeinspect.config import flags

TRAIN_OUT = "runs/detector/pipe_detector.onnx"


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("detector", help="train or evaluate the side-scan pipeline detector")
    sub = p.add_subparsers(dest="detector_command", required=True)
    tr = sub.add_parser("train", help="generate tiles, train from scratch, export ONNX (needs torch)")
    tr.add_argument("--out", default=TRAIN_OUT,
                    help=f"ONNX file to write (default {TRAIN_OUT}; the shipped model is never overwritten by default)")
    tr.add_argument("--install", action="store_true", help="write the model into the package instead of --out")
    tr.add_argument("--tiles", type=flags.integer(1, 1_000_000), default=2400, help="training tiles to generate")
    tr.add_argument("--epochs", type=flags.integer(1, 100_000), default=26, help="passes over the training tiles")
    tr.add_argument("--seed", type=flags.SEED, default=0, help="seed of the generated tiles and of the training")
    tr.add_argument("--eval-tiles", type=flags.integer(0, 1_000_000), default=300,
                    help="held-out tiles evaluated after training")
    tr.add_argument("--data-dir", default=None, help="keep the generated tiles here (reused when the config matches)")
    tr.add_argument("--init", default=None, help="continue from a saved run's weights (the .pt beside its ONNX, or an ONNX export itself)")
    tr.add_argument("--score-threshold", type=flags.real(0.0, 1.0, lo_open=True), default=None,
                    help="the model's operating score threshold, written into its metadata (default: none, i.e. 0.3)")
    tr.add_argument("--budget-min", type=flags.real(0.0, 7 * 24 * 60.0, lo_open=True), default=40.0,
                    help="wall-clock budget (generation + training): the schedule is compressed to fit")
    ev = sub.add_parser("eval", help="AP50, recall, precision, centre error, latency")
    src = ev.add_mutually_exclusive_group()
    src.add_argument("--data", help="a dataset folder: pipeinspect layout or SubPipe layout")
    src.add_argument("--tiles", type=flags.integer(1, 1_000_000), default=None,
                     help="generate this many held-out simulated tiles")
    ev.add_argument("--seed", type=flags.SEED, default=1000, help="seed of the generated held-out tiles")
    ev.add_argument("--narrow", action="store_true",
                    help="generated tiles under the older, narrow conditions only: the renderer's own display, "
                         "one-sided tiles, crossings within 45 degrees")
    ev.add_argument("--model", default=None, help="ONNX model (default: the shipped one)")
    ev.add_argument("--single-pass", action="store_true",
                    help="run each tile once (default, for this project's models: also with its ping order reversed, "
                         "the two maps averaged)")
    ev.add_argument("--yolox", action="store_true", help="the model is a standard YOLOX export")
    ev.add_argument("--input-size", type=flags.integer(16, 8192), nargs=2, default=None, metavar=("H", "W"),
                    help="YOLOX input size")
    ev.add_argument("--strides", default="8,16,32", help="YOLOX head strides, comma list (e.g. 8,16,32,64)")
    ev.add_argument("--yolox-export", choices=("auto", "raw", "decoded"), default="auto",
                    help="raw outputs (default export) or decoded in the graph (--decode_in_inference); auto tells")
    ev.add_argument("--bands", default="HF,LF", help="SubPipe bands to evaluate: HF, LF or HF,LF")
    ev.add_argument("--tile", type=flags.integer(1, 100000), nargs=2, default=None, metavar=("ROWS", "COLS"),
                    help="cut each SubPipe side into tiles of at most ROWS pings x COLS samples (default: whole side)")
    ev.add_argument("--score-threshold", type=flags.real(0.0, 1.0), default=0.3, help="threshold for recall/precision")
    ev.add_argument("--json", action="store_true", help="print the result as one JSON object")
    ev.add_argument("--out", default=None, metavar="DIR",
                    help="also write DIR/eval.json and DIR/ap_by_bin.png (AP50 per condition bin)")
    rn = sub.add_parser("run", help="detect the pipe in a side-scan XTF file; writes DIR/detections.csv (lat/lon)")
    rn.add_argument("file", help="an XTF file with port and starboard sonar channels and lat/lon navigation")
    rn.add_argument("--out", required=True, help="folder to write detections.csv and run.json into")
    rn.add_argument("--model", default=None, help="ONNX model (default: the shipped one)")
    rn.add_argument("--window-pings", type=int, default=256, help="pings per detector window (as the mission)")
    rn.add_argument("--stride-pings", type=int, default=20, help="pings between detector windows")
    rn.add_argument("--score-threshold", type=float, default=None,
                    help="detections scoring below are dropped (default: the model's operating point, else 0.3)")
    rn.add_argument("--pipe-diameter", type=float, default=0.0, help="m; places the detection on the pipe axis")
    rn.add_argument("--single-pass", action="store_true",
                    help="run each window once (default: also with its ping order reversed, the two maps averaged)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.detector_command == "train":
        try:
            from pipeinspect.training.train import run_training
        except ModuleNotFoundError as err:
            if err.name == "torch":
                print("error: training needs torch: pip install '.[train]' (pip install torch==2.13.0)", file=sys.stderr)
                return 2
            raise
        from pipeinspect.perception.detector import default_model_path

        out = default_model_path() if args.install else Path(args.out)
        report = run_training(out, tiles=args.tiles, epochs=args.epochs, seed=args.seed,
                              eval_tiles=args.eval_tiles, time_budget_s=args.budget_min * 60,
                              data_dir=Path(args.data_dir) if args.data_dir else None,
                              init=Path(args.init) if args.init else None, score_threshold=args.score_threshold)
        print(json.dumps(report))
        return 0
    if args.model and not getattr(args, "yolox", False):  # before any tiles are made or files read
        from pipeinspect.perception.detector import check_model

        check_model(args.model)
    if args.detector_command == "run":
        return _run_file(args)
    return _eval(args)


def _run_file(args: argparse.Namespace) -> int:
    from pipeinspect.record.xtf import XtfError
    from pipeinspect.training.offline import OfflineSettings, run_file

    if args.window_pings < 8 or args.stride_pings < 1 or args.pipe_diameter < 0:
        print("error: --window-pings must be >= 8, --stride-pings >= 1, --pipe-diameter >= 0", file=sys.stderr)
        return 2
    settings = OfflineSettings(args.model, args.window_pings, args.stride_pings, args.score_threshold,
                               args.pipe_diameter, flip_average=not args.single_pass)
    try:
        summary = run_file(args.file, args.out, settings)
    except (XtfError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(json.dumps({k: summary[k] for k in ("file", "pings", "detections", "detections_per_side")}))
    return 0


_EXPORTS: dict[str, bool | Literal["auto"]] = {"auto": "auto", "raw": False, "decoded": True}


def _bands(text: str) -> tuple[Any, ...]:
    from pipeinspect.training.subpipe import SubPipeError

    bands = tuple(b.strip().upper() for b in text.split(",") if b.strip())
    if not bands or any(b not in ("HF", "LF") for b in bands):
        raise SubPipeError([f"--bands: expected HF, LF or HF,LF, got {text!r}"])
    return bands


def _eval(args: argparse.Namespace) -> int:
    from pipeinspect.perception.detector import Detector, OnnxDetector
    from pipeinspect.perception.yolox import YoloxDetector
    from pipeinspect.training.evaluate import evaluate, plot_bins
    from pipeinspect.training.labels import LabeledTile
    from pipeinspect.training.subpipe import SubPipeError

    # the model and --out first: a bad one fails before minutes of tile generation or reading
    det: Detector
    if args.yolox:
        if not args.model:
            print("error: --yolox needs --model PATH", file=sys.stderr)
            return 2
        try:
            strides = tuple(int(x) for x in args.strides.split(","))
        except ValueError:
            print(f"error: --strides: expected a comma list of integers such as 8,16,32, got {args.strides!r}",
                  file=sys.stderr)
            return 2
        try:
            det = YoloxDetector(args.model, tuple(args.input_size) if args.input_size else None, strides=strides,
                                score_threshold=0.05, decoded=_EXPORTS[args.yolox_export])
        except ValueError as err:
            print(f"error: --model {args.model} (YOLOX): {err}", file=sys.stderr)
            return 2
    else:
        det = OnnxDetector(args.model, threads=1, score_threshold=0.05, flip_average=not args.single_pass)
    out_dir = Path(args.out) if args.out else None
    if out_dir is not None and out_dir.exists() and not out_dir.is_dir():
        print(f"error: --out {out_dir}: exists and is not a folder", file=sys.stderr)
        return 2
    tiles: Sequence[LabeledTile]
    if args.data:
        root = Path(args.data)
        if not root.is_dir():
            print(f"error: --data {root}: not a folder", file=sys.stderr)
            return 2
        # present in any form (a fifo, a folder, a link loop): a pipeinspect dataset, refused by its reader,
        # not a SubPipe tree with a confusing 'no SSS_HF_images folder'
        if os.path.lexists(root / "annotations.json"):
            from pipeinspect.training.dataset import read_dataset
            from pipeinspect.training.labels import LabelError
            from pipeinspect.training.netpbm import NetpbmError

            try:
                tiles = read_dataset(root)
            except (LabelError, NetpbmError) as err:
                print(f"error: --data {root}: {err}", file=sys.stderr)
                return 2
        else:
            from pipeinspect.training.subpipe import read_subpipe

            try:
                subpipe = read_subpipe(root, _bands(args.bands), tile=tuple(args.tile) if args.tile else None)
            except SubPipeError as err:
                print(f"error: --data {root}: {err}", file=sys.stderr)
                return 2
            print(f"subpipe: {json.dumps(subpipe.summary())}", file=sys.stderr)
            tiles = subpipe  # decodes the images as the evaluation asks for them
    else:
        from pipeinspect.training.dataset import DatasetConfig, generate_with_bar

        cfg = DatasetConfig(tiles=args.tiles or 200, seed=args.seed, split="test")
        if args.narrow:
            cfg = replace(cfg, display_chains=False, two_sided_fraction=0.0, max_crossing_deg=45.0)
        tiles = generate_with_bar(cfg, "held-out tiles")
    try:
        res = evaluate(det, tiles, score_threshold=args.score_threshold).as_dict()
    except SubPipeError as err:  # pixels are decoded during evaluation: a truncated image shows there
        print(f"error: --data {args.data}: {err}", file=sys.stderr)
        return 2
    keys = ["ap50", "ap10", "recall", "precision", "center_error_m_median", "cross_error_m_median",
            "orientation_error_deg_median", "orientation_error_deg_p90", "latency_ms_p50"]
    doc = {k: res[k] for k in keys} | {"tiles": res["tiles"], "objects": res["objects"], "bins": res["bins"]}
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "eval.json").write_text(json.dumps(doc, indent=2) + "\n")
        source = args.data or f"{res['tiles']} held-out simulated tiles{' (narrow)' if args.narrow else ''}, seed {args.seed}"
        plot_bins(res["bins"] or {}, out_dir / "ap_by_bin.png", f"AP50 per condition — {source}")
    if args.json:
        print(json.dumps(doc))
    else:
        for k in keys + ["tiles", "objects"]:
            print(f"{k:30s} {res[k]}")
        for cond, bins in (res["bins"] or {}).items():
            print(f"{cond:30s} " + "  ".join(f"{name}: {_fmt(v['ap50'])} (n={v['objects']})" for name, v in bins.items()))
        if out_dir is not None:
            print(f"wrote {out_dir / 'eval.json'} and {out_dir / 'ap_by_bin.png'}")
    return 0


def _fmt(v: object) -> str:
    return "-" if v is None else f"{float(v):.3f}"  # type: ignore[arg-type]
