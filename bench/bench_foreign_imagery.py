"""The detector on side-scan imagery it was never trained on: tiles of two independent renderers.

``bench/foreign_sidescan.py`` (renderer A) and ``bench/foreign_sidescan_b.py`` (renderer B) are
side-scan simulators written by two authors who saw neither pipeinspect's sonar or training code
nor each other's renderer: their own seabeds, backscatter laws, shadows, speckle, free spans,
trawl scars, fish or multipath, display chains. They are for measuring only: never train on them,
or their figures no longer say anything about imagery from elsewhere. Looks: A ``logbright`` (log
display, many looks, grey water column, bright first bottom return), ``klein`` (amplitude display,
single-look speckle, imperfect TVG), ``twosided`` (port | starboard, nadir in the middle); B
``hires`` (600-900 kHz, 30-75 m), ``lowfreq`` (100-400 kHz, 75-150 m), ``fullwidth`` (two-sided).
Labels follow pipeinspect's convention (the pipe's own echo, padded, at least 12 px), each
renderer reading it its own way (B splits a pipe where its echo fades below a quarter of the
return, and boxes pipes up to 90 % buried that barely show).

For each model: AP50 per look, and per condition bin over a renderer's looks, AP at IoU 0.1 (was
each pipe found at all, wherever the renderer ends its box), beside the model's AP50 on the
project's own held-out tiles (same count, ``--own-seed``) and the ratio foreign / own.

    .venv/bin/python bench/bench_foreign_imagery.py [--renderer a b] [--tiles 300] [--seed 1] [--model A.onnx B.onnx]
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
# renderer → (script, its flag for the look, looks)
RENDERERS = {"a": ("foreign_sidescan.py", "--style", ("logbright", "klein", "twosided")),
             "b": ("foreign_sidescan_b.py", "--look", ("hires", "lowfreq", "fullwidth"))}


def foreign_set(renderer: str, look: str, tiles: int, seed: int, cache: Path) -> Path:
    """A renderer's tiles for one look (generated once into ``cache``)."""
    script, flag, _ = RENDERERS[renderer]
    out = cache / f"{renderer}_{look}_n{tiles}_s{seed}"
    if not (out / "annotations.json").is_file():
        subprocess.run([sys.executable, str(HERE / script), "--tiles", str(tiles), "--seed", str(seed),
                        flag, look, "--out", str(out)], check=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--renderer", nargs="*", choices=sorted(RENDERERS), default=sorted(RENDERERS))
    ap.add_argument("--tiles", type=int, default=300, help="tiles per look (and of the own held-out set)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the foreign tiles")
    ap.add_argument("--own-seed", type=int, default=424242, help="seed of the project's own held-out tiles")
    ap.add_argument("--model", type=Path, nargs="*", default=None, help="ONNX models (default: the shipped one)")
    ap.add_argument("--out", type=Path, default=Path("runs/bench_foreign"), help="tiles cache, foreign.json, PNGs")
    ap.add_argument("--flip-average", action="store_true",
                    help="each tile also with its ping order reversed, the maps averaged (as `detector eval` does)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    sets = {(r, look): read_dataset(foreign_set(r, look, args.tiles, args.seed, args.out))
            for r in args.renderer for look in RENDERERS[r][2]}
    own = generate_with_bar(DatasetConfig(tiles=args.tiles, seed=args.own_seed, split="test"), "own held-out tiles")
    report: dict[str, dict[str, object]] = {}
    for model in args.model or [default_model_path()]:
        det = OnnxDetector(model, threads=1, score_threshold=0.05, flip_average=args.flip_average)
        own_ap = evaluate(det, own).ap50
        print(f"{model.name}: own held-out AP50 {own_ap:.3f} (seed {args.own_seed})")
        entry: dict[str, object] = {"own_ap50": own_ap}
        for r in args.renderer:
            per_look = {look: evaluate(det, sets[(r, look)]).ap50 for look in RENDERERS[r][2]}
            pooled = evaluate(det, [t for look in RENDERERS[r][2] for t in sets[(r, look)]])
            entry[r] = {"foreign_ap50": pooled.ap50, "foreign_ap10": pooled.ap10, "ratio": pooled.ap50 / own_ap,
                        "per_look": per_look,
                        "recall": pooled.recall, "precision": pooled.precision, "bins": pooled.bins}
            plot_bins(pooled.bins or {}, args.out / f"ap_by_bin_{r}_{model.stem}.png",
                      f"AP50 per condition, foreign renderer {r.upper()} (seed {args.seed}) - {model.name}")
            print(f"  renderer {r.upper()}: AP50 {pooled.ap50:.3f} (ratio to own {pooled.ap50 / own_ap:.2f}; AP at IoU "
                  f"0.1 {pooled.ap10:.3f}; recall "
                  f"{pooled.recall:.3f}, precision {pooled.precision:.3f} at score 0.3); per look: "
                  + ", ".join(f"{k} {v:.3f}" for k, v in per_look.items()))
            for cond, bins in (pooled.bins or {}).items():
                cells = [f"{b} {v['ap50']:.2f} ({v['objects']})" for b, v in bins.items() if v["ap50"] is not None]
                print(f"    {cond}: " + ", ".join(cells))
        report[model.name] = entry
    (args.out / "foreign.json").write_text(json.dumps({"tiles": args.tiles, "seed": args.seed,
                                                       "own_seed": args.own_seed, "models": report}, indent=2) + "\n")


if __name__ == "__main__":
    main()
