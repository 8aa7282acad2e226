"""The detector on side-scan imagery it was never trained on: tiles of an independent renderer.

``bench/foreign_sidescan.py`` is a second side-scan simulator, written without looking at
pipeinspect's sonar or training code (its own seabed, backscatter law, shadows by ray casting,
free spans, trawl scars, fish, display chains). It is for measuring only: never train on it,
or its figure no longer says anything about imagery from elsewhere. Three looks: ``logbright``
(log display, many looks, grey water column, bright first bottom return), ``klein`` (amplitude
display, single-look speckle, imperfect TVG) and ``twosided`` (port | starboard, nadir in the
middle). Labels follow pipeinspect's convention (the pipe's own echo, padded, ≥ 12 px).

For each model: AP50 per look, and per condition bin over all looks, beside the model's AP50 on
the project's own held-out tiles (same count, ``--own-seed``) and the ratio foreign / own.

    .venv/bin/python bench/bench_foreign_imagery.py [--tiles 300] [--seed 1] [--model A.onnx B.onnx] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from pipeinspect.perception.detector import OnnxDetector, default_model_path
from pipeinspect.training.dataset import DatasetConfig, generate_with_bar, read_dataset
from pipeinspect.training.evaluate import evaluate, plot_bins

HERE = Path(__file__).resolve().parent
LOOKS = ("logbright", "klein", "twosided")


def foreign_set(look: str, tiles: int, seed: int, cache: Path) -> Path:
    """The renderer's tiles for one look (generated once into ``cache``)."""
    out = cache / f"{look}_n{tiles}_s{seed}"
    if not (out / "annotations.json").is_file():
        subprocess.run([sys.executable, str(HERE / "foreign_sidescan.py"), "--tiles", str(tiles), "--seed", str(seed),
                        "--style", look, "--out", str(out)], check=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tiles", type=int, default=300, help="tiles per look (and of the own held-out set)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the foreign tiles")
    ap.add_argument("--own-seed", type=int, default=424242, help="seed of the project's own held-out tiles")
    ap.add_argument("--model", type=Path, nargs="*", default=None, help="ONNX models (default: the shipped one)")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_foreign"), help="tiles cache, foreign.json, PNGs")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    sets = {look: read_dataset(foreign_set(look, args.tiles, args.seed, args.out)) for look in LOOKS}
    own = generate_with_bar(DatasetConfig(tiles=args.tiles, seed=args.own_seed, split="test"), "own held-out tiles")
    report: dict[str, dict[str, object]] = {}
    for model in args.model or [default_model_path()]:
        det = OnnxDetector(model, threads=1, score_threshold=0.05)
        own_ap = evaluate(det, own).ap50
        per_look = {look: evaluate(det, tiles).ap50 for look, tiles in sets.items()}
        pooled = evaluate(det, [t for tiles in sets.values() for t in tiles])
        report[model.name] = {"own_ap50": own_ap, "foreign_ap50": pooled.ap50, "ratio": pooled.ap50 / own_ap,
                              "per_look": per_look, "recall": pooled.recall, "precision": pooled.precision,
                              "bins": pooled.bins}
        plot_bins(pooled.bins or {}, args.out / f"ap_by_bin_{model.stem}.png",
                  f"AP50 per condition, foreign renderer (seed {args.seed}) - {model.name}")
        print(f"{model.name}: own held-out AP50 {own_ap:.3f} (seed {args.own_seed}); foreign AP50 {pooled.ap50:.3f} "
              f"(ratio {pooled.ap50 / own_ap:.2f}; recall {pooled.recall:.3f}, precision {pooled.precision:.3f} "
              f"at score 0.3)")
        print("  per look: " + ", ".join(f"{k} {v:.3f}" for k, v in per_look.items()))
        for cond, bins in (pooled.bins or {}).items():
            cells = [f"{b} {v['ap50']:.2f} ({v['objects']})" for b, v in bins.items() if v["ap50"] is not None]
            print(f"  {cond}: " + ", ".join(cells))
    (args.out / "foreign.json").write_text(json.dumps({"tiles": args.tiles, "seed": args.seed,
                                                       "own_seed": args.own_seed, "models": report}, indent=2) + "\n")


if __name__ == "__main__":
    main()
