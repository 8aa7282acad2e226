"""Throw damaged FILES at every command that reads one, and count what happens.

    nice .venv/bin/python scripts/hostile_files.py [--section dataset,subpipe,xtf,model,verify,resume]
                                                   [--seed 0] [--limit 60] [--report cases.jsonl] [-v]

``scripts/hostile_input.py`` covers scenario YAML, CLI flags, campaign specs and IMC datagrams;
this one covers the other file inputs. Sections (each prints its counts):

* dataset: ``detector eval --data DIR`` on a pipeinspect dataset (``images/*.pgm``,
  ``labels/*.txt``, ``annotations.json`` with per-image ``sonar``) written by
  :func:`~pipeinspect.training.dataset.write_dataset`, one file damaged per case: truncated,
  garbage, colour, 16-bit, zero-size and decompression-bomb PGMs; YOLO lines with NaN, inf,
  negative, huge or too few values; COCO with missing keys, wrong types, duplicate ids, bboxes
  of the wrong length, ``sonar`` of the wrong type or disagreeing with the labels; an empty
  folder and symlink loops;
* subpipe: the same command on a SubPipe tree (``DATA/ChunkN/SSS_{HF,LF}_images/...``), each
  kind of file damaged;
* xtf: ``detector run FILE.xtf`` on a recording of ``pipeinspect run --record xtf``, truncated
  at random points, random bytes flipped in the file and ping headers, channel counts, sample
  counts, bytes per sample, weights, slant ranges and navigation set to nonsense, pings out of
  time order, files that are not XTF at all;
* model: ``--model FILE`` of ``detector eval``, ``detector run`` and ``run --perception
  detector``: not ONNX, empty, truncated, ONNX graphs with the wrong input or outputs, bad
  metadata;
* verify: ``verify --properties/--pctl/--rates/--calibration/--scenario`` damaged;
* resume: ``evaluate`` and ``campaign`` resuming a folder whose state file is damaged.

Each case runs ``pipeinspect.cli.main`` in a forked child with a wall-clock limit. A "clean
error" is exit 2 with an ``error:`` line and no traceback (as in ``hostile_input.py``); a "traceback" is any traceback or
``internal error`` line; a "hang" is a case killed at its limit; "accepted" is a damaged
input the command took (exit 0); "valid run" / "refused valid" are the cases whose input is
unusual but valid (16-bit PGM, empty label file, ...). ``--report`` writes one JSON line per
case: section, name, command, exit status, verdict, the last stderr line.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import struct
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "scripts"))
import hostile_input  # noqa: E402 - the sibling script's forked-child runner

NAN, INF = float("nan"), float("inf")


# -- running one case in a forked child (hostile_input's runner, with this script's verdicts) ----

def in_child(fn: Callable[[], int], limit: float) -> tuple[str, int | None, str]:
    """Run ``fn`` in a forked child with ``limit`` wall seconds; (verdict, exit code, stderr)."""
    return hostile_input.in_child(fn, limit, judge)


def judge(code: int | None, stderr: str) -> str:
    if "Traceback" in stderr or "internal error" in stderr or (code is not None and code < 0):
        return "traceback"
    if code == 0:
        return "accepted"
    if code == 2 and any(line.startswith("error:") for line in stderr.splitlines()):
        return "clean error"  # (a property's parse error shows its line and a caret under the error line)
    return f"exit {code}"


def cli(argv: list[str]) -> Callable[[], int]:
    def run() -> int:
        from pipeinspect.cli import main

        return main(argv)
    return run


@dataclass
class Case:
    name: str
    argv: list[str]
    valid: bool | None = False  # True: unusual but valid input, it must be accepted; None: either is right
    limit: float | None = None


@dataclass
class Section:
    name: str
    cases: list[Case] = field(default_factory=list)

    def add(self, name: str, argv: list[str], valid: bool | None = False, limit: float | None = None) -> None:
        self.cases.append(Case(name, argv, valid, limit))


def run_section(sec: Section, limit: float, report: Any, verbose: bool) -> Counter[str]:
    counts: Counter[str] = Counter()
    print(f"{sec.name} ({len(sec.cases)} cases):", flush=True)
    for c in sec.cases:
        verdict, code, err = in_child(cli(c.argv), c.limit or limit)
        if c.valid:
            verdict = {"accepted": "valid run", "clean error": "refused valid"}.get(verdict, verdict)
        elif c.valid is None:  # damage the reader may ignore (a byte of a field it does not use) or refuse
            verdict = {"accepted": "tolerated", "clean error": "tolerated"}.get(verdict, verdict)
        counts[verdict] += 1
        lines = err.strip().splitlines()
        last = lines[-1] if lines else ""
        if verbose or verdict not in ("clean error", "valid run", "tolerated"):
            print(f"  {verdict}: {c.name}: exit {code}: {last[:240]}", flush=True)
        if report is not None:
            report.write(json.dumps({"section": sec.name, "name": c.name, "command": "pipeinspect " + " ".join(c.argv),
                                     "exit": code, "verdict": verdict, "traceback": "Traceback" in err,
                                     "internal_error": "internal error" in err, "last_stderr": last[:500]}) + "\n")
            report.flush()
    print("  " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())), flush=True)
    return counts


# -- 1. pipeinspect dataset folders ---------------------------------------------------------------

def pgm(w: int, h: int, maxval: int = 255, data: bytes | None = None, magic: bytes = b"P5") -> bytes:
    size = w * h * (2 if maxval > 255 else 1)
    return magic + b"\n%d %d\n%d\n" % (w, h, maxval) + (data if data is not None else bytes(max(size, 0)))


def pgm_damage(rng: random.Random, good: bytes) -> list[tuple[str, bytes, bool]]:
    """(name, bytes, valid) for one image file."""
    w, h = (int(v) for v in good.split(b"\n")[1].split())  # as write_pgm writes: P5\nW H\n255\n
    raw = good[good.index(b"255\n") + 4:]
    big16 = b"".join(struct.pack(">H", b * 257) for b in raw)
    out = [
        ("empty file", b"", False), ("magic only", b"P5", False), ("truncated header", good[:8], False),
        ("truncated pixels", good[:1000], False), ("garbage", bytes(rng.randrange(256) for _ in range(4096)), False),
        ("colour P6", pgm(16, 16, data=bytes(16 * 16 * 3), magic=b"P6"), False),
        ("maxval 0", pgm(w, h, 0, raw), False), ("maxval 70000", pgm(w, h, 70000, big16 + big16), False),
        ("maxval -1", b"P5\n%d %d\n-1\n" % (w, h) + raw, False),
        ("16-bit 65535", pgm(w, h, 65535, big16), True), ("16-bit 1000", pgm(w, h, 1000, b"".join(struct.pack(">H", b * 1000 // 255) for b in raw)), True),
        ("maxval 15", pgm(w, h, 15, bytes(b % 16 for b in raw)), True),
        ("zero-size 0x0", pgm(0, 0), False), ("zero width", pgm(0, h), False), ("zero height", pgm(w, 0), False),
        ("1x1", pgm(1, 1), True), ("negative size", b"P5\n-5 10\n255\n" + bytes(50), False),
        ("bomb 100000x100000", b"P5\n100000 100000\n255\n" + bytes(1000), False),
        ("bomb 20000x20000", b"P5\n20000 20000\n255\n" + bytes(1000), False),
        ("12000x12000 truncated", b"P5\n12000 12000\n255\n" + bytes(1000), False),
        ("ascii P2 junk", b"P2\n4 4\n255\n1 2 x y\n", False), ("ascii P2 over maxval", b"P2\n2 2\n10\n1 200 3 4\n", False),
        ("NUL header", b"P5\n\x00\x00 %d\n255\n" % h + raw, False), ("size in words", b"P5\nten ten\n255\n" + raw, False),
        ("odd size 10x7", pgm(10, 7), True),
    ]
    return out


def make_dataset(root: Path) -> None:
    from pipeinspect.training.dataset import DatasetConfig, generate, write_dataset

    write_dataset(generate(DatasetConfig(tiles=4, seed=3, split="test", track_pings=256)), root)


def dataset_section(tmp: Path, rng: random.Random) -> Section:
    sec = Section("dataset")
    base = tmp / "ds_base"
    make_dataset(base)
    coco = json.loads((base / "annotations.json").read_text())
    img0 = "images/" + Path(coco["images"][0]["file_name"]).name
    labelled = [im for im in coco["images"] if (base / "labels" / (Path(im["file_name"]).stem + ".txt")).read_text()]
    lab0 = "labels/" + Path(labelled[0]["file_name"]).stem + ".txt"
    n = 0

    def variant(name: str, edit: Callable[[Path], None], valid: bool = False) -> None:
        nonlocal n
        n += 1
        d = tmp / f"ds{n:03d}"
        shutil.copytree(base, d, symlinks=True)
        edit(d)
        sec.add(f"{name}", ["detector", "eval", "--data", str(d), "--json"], valid)

    variant("untouched", lambda d: None, True)
    good = (base / img0).read_bytes()
    for name, content, valid in pgm_damage(rng, good):
        variant(f"image {name}", lambda d, c=content: (d / img0).write_bytes(c), valid)

    def img_dir(d: Path) -> None:
        (d / img0).unlink()
        (d / img0).mkdir()
    variant("image is a folder", img_dir)
    variant("image missing", lambda d: (d / img0).unlink())

    def img_loop(d: Path) -> None:
        (d / img0).unlink()
        (d / img0).symlink_to(d / img0)
    variant("image symlink loop", img_loop)

    for name, text in [("NaN", "0 nan 0.5 0.1 0.1"), ("inf", "0 0.5 inf 0.1 0.1"), ("-inf w", "0 0.5 0.5 -inf 0.1"),
                       ("negative", "0 -0.5 0.5 0.1 0.1"), ("huge", "0 0.5 0.5 1e300 0.1"), ("1e400", "0 1e400 0.5 0.1 0.1"),
                       ("4 fields", "0 0.5 0.5 0.1"), ("6 fields", "0 0.5 0.5 0.1 0.1 9"), ("words", "a b c d e"),
                       ("float class", "0.5 0.5 0.5 0.1 0.1"), ("class 1e20", "1e20 0.5 0.5 0.1 0.1"),
                       ("class -1", "-1 0.5 0.5 0.1 0.1"), ("class nan", "nan 0.5 0.5 0.1 0.1"),
                       ("zero w", "0 0.5 0.5 0 0.1"), ("NUL", "0 0.5\x00 0.5 0.1 0.1"), ("extra box", None)]:
        if text is None:  # labels and the sonar metadata's per-box lists disagree
            variant(f"labels {name}", lambda d: (d / lab0).write_text((d / lab0).read_text() + "0 0.5 0.5 0.1 0.1\n"))
        else:
            variant(f"labels {name}", lambda d, t=text: (d / lab0).write_text(t + "\n"))
    variant("labels binary", lambda d: (d / lab0).write_bytes(bytes(range(256))))
    variant("labels emptied (its sonar box lists name a box)", lambda d: (d / lab0).write_text(""))

    def lab_dir(d: Path) -> None:
        (d / lab0).unlink()
        (d / lab0).mkdir()
    variant("labels file is a folder", lab_dir)

    def coco_edit(fn: Callable[[dict[str, Any]], Any]) -> Callable[[Path], None]:
        def edit(d: Path) -> None:
            doc = json.loads((d / "annotations.json").read_text())
            got = fn(doc)
            (d / "annotations.json").write_text(json.dumps(doc if got is None else got))
        return edit

    def set_(path: str, value: Any) -> Callable[[dict[str, Any]], Any]:
        def fn(doc: dict[str, Any]) -> None:
            node: Any = doc
            keys = [int(k) if k.lstrip("-").isdigit() else k for k in path.split(".")]
            for k in keys[:-1]:
                node = node[k]
            node[keys[-1]] = value
        return fn

    def del_(path: str) -> Callable[[dict[str, Any]], Any]:
        def fn(doc: dict[str, Any]) -> None:
            node: Any = doc
            keys = [int(k) if k.isdigit() else k for k in path.split(".")]
            for k in keys[:-1]:
                node = node[k]
            del node[keys[-1]]
        return fn

    raw_cases: list[tuple[str, bytes]] = [
        ("not JSON", b"{images: ["), ("empty", b""), ("binary", bytes(range(256))), ("a list", b"[]"), ("null", b"null"),
        ("a number", b"42"), ("deep nesting", b"[" * 100000 + b"]" * 100000), ("utf-16", json.dumps(coco).encode("utf-16")),
    ]
    for name, content in raw_cases:
        variant(f"coco {name}", lambda d, c=content: (d / "annotations.json").write_bytes(c))
    ann0 = next(i for i, a in enumerate(coco["annotations"]))
    for name, fn in [
        ("no images key", del_("images")), ("images a dict", set_("images", {"a": 1})), ("images a number", set_("images", 5)),
        ("images of ints", set_("images", [1, 2])), ("images empty", set_("images", [])),
        ("image without id", del_("images.0.id")), ("image without file_name", del_("images.0.file_name")),
        ("id a word", set_("images.0.id", "abc")), ("id null", set_("images.0.id", None)), ("id 1.5", set_("images.0.id", 1.5)),
        ("duplicate ids", set_("images.1.id", coco["images"][0]["id"])),
        ("duplicate file_name", set_("images.1.file_name", coco["images"][0]["file_name"])),
        ("file_name int", set_("images.0.file_name", 5)), ("file_name null", set_("images.0.file_name", None)),
        ("file_name a list", set_("images.0.file_name", ["a"])), ("file_name empty", set_("images.0.file_name", "")),
        ("file_name ../", set_("images.0.file_name", "../../../../etc/hostname")),
        ("file_name absolute", set_("images.0.file_name", "/etc/hostname")),
        ("file_name a folder", set_("images.0.file_name", "images")),
        ("width a word", set_("images.0.width", "wide")),
        ("annotations a dict", set_("annotations", {"x": 1})), ("annotations null", set_("annotations", None)),
        ("annotation a number", set_("annotations", [3])),
        ("bbox 3 long", set_(f"annotations.{ann0}.bbox", [1, 2, 3])), ("bbox 5 long", set_(f"annotations.{ann0}.bbox", [1, 2, 3, 4, 5])),
        ("bbox words", set_(f"annotations.{ann0}.bbox", ["a", "b", "c", "d"])), ("bbox null", set_(f"annotations.{ann0}.bbox", None)),
        ("bbox NaN", set_(f"annotations.{ann0}.bbox", [NAN, 1, 2, 3])), ("bbox a string", set_(f"annotations.{ann0}.bbox", "1234")),
        ("annotation no image_id", del_(f"annotations.{ann0}.image_id")),
        ("annotation unknown image_id", set_(f"annotations.{ann0}.image_id", 999)),
        ("annotation image_id a list", set_(f"annotations.{ann0}.image_id", [1])),
        ("sonar a list", set_("images.0.sonar", [1, 2])), ("sonar a string", set_("images.0.sonar", "ab")),
        ("sonar a number", set_("images.0.sonar", 3)), ("sonar null", set_("images.0.sonar", None)),
        ("sonar range a word", set_("images.0.sonar.range", "far")), ("sonar range NaN", set_("images.0.sonar.range", NAN)),
        ("sonar range negative", set_("images.0.sonar.range", -5.0)),
        ("sonar samples 0", set_("images.0.sonar.samples_per_side", 0)),
        ("sonar window_pings 0", set_("images.0.sonar.window_pings", 0)),
        ("sonar altitude a list", set_("images.0.sonar.altitude", [1])),
        ("sonar two_sided a word", set_("images.0.sonar.two_sided", "maybe")),
        ("sonar side a number", set_("images.0.sonar.side", 7)),
    ]:
        variant(f"coco {name}", coco_edit(fn))
    for name, fn in [("sonar empty", set_("images.0.sonar", {})), ("sonar without range", del_("images.0.sonar.range"))]:
        variant(f"coco {name}", coco_edit(fn), True)  # the metadata is optional: without it, no metres
    variant("labels huge class", lambda d: (d / lab0).write_text("99999999999999999999 0.5 0.5 0.1 0.1\n"), True)
    li = coco["images"].index(labelled[0])
    for key, value in [("box_theta", []), ("box_crossing_deg", ["steep"]), ("box_burial", None), ("box_ground_range", 5.0),
                       ("box_rel_bearing", [None]), ("box_side", [[1]]), ("box_crossing_deg", [NAN])]:
        variant(f"coco sonar {key}={value!r}", coco_edit(set_(f"images.{li}.sonar.{key}", value)))
    variant("coco sonar box lists removed", coco_edit(lambda doc: [doc["images"][li]["sonar"].pop(k) for k in
                                                                     ("box_theta", "box_crossing_deg")] and None), True)

    def empty(d: Path) -> None:
        shutil.rmtree(d)
        d.mkdir()
    variant("empty folder", empty)

    def loop_images(d: Path) -> None:
        shutil.rmtree(d / "images")
        (d / "images").symlink_to(d)
    variant("images/ a symlink to the dataset", loop_images)

    def coco_loop(d: Path) -> None:
        (d / "annotations.json").unlink()
        (d / "annotations.json").symlink_to(d / "annotations.json")
    variant("annotations.json symlink loop", coco_loop)

    def coco_dir(d: Path) -> None:
        (d / "annotations.json").unlink()
        (d / "annotations.json").mkdir()
    variant("annotations.json a folder", coco_dir)
    variant("annotations.json unreadable (fifo)", lambda d: ((d / "annotations.json").unlink(), os.mkfifo(d / "annotations.json")))
    sec.add("--data a file", ["detector", "eval", "--data", str(base / "annotations.json")])
    sec.add("--data missing", ["detector", "eval", "--data", str(tmp / "nope")])
    return sec


# -- 2. SubPipe trees --------------------------------------------------------------------------------

def make_subpipe(root: Path) -> None:
    """Chunk0 HF (64×16 P5, YOLO labels), Chunk1 LF (40×12 P4, COCO labels)."""
    import numpy as np

    from pipeinspect.training.netpbm import write_pgm

    hf = root / "DATA" / "Chunk0" / "SSS_HF_images"
    for sub in ("Image", "YOLO_Annotation"):
        (hf / sub).mkdir(parents=True)
    cols = np.tile(np.arange(64, dtype=np.uint8) * 3, (16, 1))
    write_pgm(hf / "Image" / "1000.pbm", cols)
    write_pgm(hf / "Image" / "1001.pbm", cols)
    (hf / "YOLO_Annotation" / "1000.txt").write_text("0 0.75 0.5 0.1 0.4\n0 0.5 0.5 0.2 0.2\n")
    lf = root / "DATA" / "Chunk1" / "SSS_LF_images"
    for sub in ("Image", "COCO_Annotation"):
        (lf / sub).mkdir(parents=True)
    bits = np.zeros((12, 40), np.uint8)
    bits[2:5, 3:12] = 1
    (lf / "Image" / "2000.pbm").write_bytes(b"P4\n40 12\n" + np.packbits(bits, axis=1).tobytes())
    coco = {"images": [{"id": 7, "file_name": "2000.pbm", "width": 40, "height": 12}],
            "annotations": [{"id": 1, "image_id": 7, "category_id": 1, "bbox": [3, 2, 9, 3]}],
            "categories": [{"id": 1, "name": "pipeline"}]}
    (lf / "COCO_Annotation" / "coco_format.json").write_text(json.dumps(coco))


def subpipe_section(tmp: Path, rng: random.Random) -> Section:
    sec = Section("subpipe")
    base = tmp / "sp_base"
    make_subpipe(base)
    hf = Path("DATA/Chunk0/SSS_HF_images")
    lf = Path("DATA/Chunk1/SSS_LF_images")
    img = hf / "Image" / "1000.pbm"
    yolo = hf / "YOLO_Annotation" / "1000.txt"
    coco_path = lf / "COCO_Annotation" / "coco_format.json"
    n = 0

    def variant(name: str, edit: Callable[[Path], Any], valid: bool = False, extra: tuple[str, ...] = ()) -> None:
        nonlocal n
        n += 1
        d = tmp / f"sp{n:03d}"
        shutil.copytree(base, d, symlinks=True)
        edit(d)
        sec.add(name, ["detector", "eval", "--data", str(d), "--json", *extra], valid)

    variant("untouched", lambda d: None, True)
    variant("untouched, tiled", lambda d: None, True, ("--tile", "4", "8"))
    good = (base / img).read_bytes()
    for name, content, valid in pgm_damage(rng, good):
        if "1x1" in name:  # a two-sided image needs two columns
            valid = False
        variant(f"image {name}", lambda d, c=content: (d / img).write_bytes(c), valid)
    variant("LF bitmap truncated", lambda d: (d / lf / "Image" / "2000.pbm").write_bytes(b"P4\n40 12\n\x00\x01"))

    def img_dir(d: Path) -> None:
        (d / img).unlink()
        (d / img).mkdir()
    variant("image is a folder", img_dir)

    def img_loop(d: Path) -> None:
        (d / img).unlink()
        (d / img).symlink_to(d / img)
    variant("image symlink loop", img_loop)
    variant("Image/ is a file", lambda d: (shutil.rmtree(d / hf / "Image"), (d / hf / "Image").write_text("x")))
    variant("Image/ empty", lambda d: [p.unlink() for p in (d / hf / "Image").iterdir()])
    for name, text in [("NaN", "0 nan 0.5 0.1 0.1"), ("inf", "0 0.5 inf 0.1 0.1"), ("negative", "0 -0.5 0.5 0.1 0.1"),
                       ("huge", "0 0.5 0.5 1e300 0.1"), ("4 fields", "0 0.5 0.5 0.1"), ("words", "a b c d e"),
                       ("outside", "0 1.5 0.5 0.1 0.1"), ("zero size", "0 0.5 0.5 0 0")]:
        variant(f"yolo {name}", lambda d, t=text: (d / yolo).write_text(t + "\n"))
    variant("yolo binary", lambda d: (d / yolo).write_bytes(bytes(range(256))))
    variant("yolo a folder", lambda d: ((d / yolo).unlink(), (d / yolo).mkdir()), True)

    def coco_edit(fn: Callable[[dict[str, Any]], None]) -> Callable[[Path], None]:
        def edit(d: Path) -> None:
            doc = json.loads((d / coco_path).read_text())
            fn(doc)
            (d / coco_path).write_text(json.dumps(doc))
        return edit

    for name, content in [("not JSON", b"{"), ("empty", b""), ("binary", bytes(range(256))), ("a list", b"[1]"),
                          ("deep nesting", b"[" * 100000 + b"]" * 100000)]:
        variant(f"coco {name}", lambda d, c=content: (d / coco_path).write_bytes(c))
    im0: Callable[[dict[str, Any]], dict[str, Any]] = lambda doc: doc["images"][0]  # noqa: E731
    an0: Callable[[dict[str, Any]], dict[str, Any]] = lambda doc: doc["annotations"][0]  # noqa: E731
    for name, fn in [
        ("no file_name", lambda doc: im0(doc).pop("file_name")), ("no id", lambda doc: im0(doc).pop("id")),
        ("width a word", lambda doc: im0(doc).update(width="wide")), ("width a list", lambda doc: im0(doc).update(width=[40])),
        ("width wrong", lambda doc: im0(doc).update(width=41)), ("height NaN", lambda doc: im0(doc).update(height=NAN)),
        ("height inf", lambda doc: im0(doc).update(height=INF)),
        ("file_name null", lambda doc: im0(doc).update(file_name=None)),
        ("duplicate ids", lambda doc: doc["images"].append(dict(im0(doc), file_name="2001.pbm"))),
        ("bbox 3 long", lambda doc: an0(doc).update(bbox=[1, 2, 3])), ("bbox NaN", lambda doc: an0(doc).update(bbox=[NAN, 1, 2, 3])),
        ("bbox inf", lambda doc: an0(doc).update(bbox=[1, 1, INF, 3])), ("bbox negative size", lambda doc: an0(doc).update(bbox=[5, 5, -3, -3])),
        ("bbox far outside", lambda doc: an0(doc).update(bbox=[500, 2, 9, 3])),
        ("unknown image_id", lambda doc: an0(doc).update(image_id=99)),
        ("images a dict", lambda doc: doc.update(images={})),
    ]:
        variant(f"coco {name}", coco_edit(fn))
    variant("coco file a folder", lambda d: ((d / coco_path).unlink(), (d / coco_path).mkdir()))

    def chunk_loop(d: Path) -> None:
        (d / "DATA" / "Chunk0" / "loop").symlink_to(d / "DATA")
    variant("symlink loop in the tree", chunk_loop, True)

    def band_loop(d: Path) -> None:
        (d / "DATA" / "Chunk2").mkdir()
        (d / "DATA" / "Chunk2" / "SSS_HF_images").symlink_to(d / "DATA" / "Chunk2" / "SSS_HF_images")
    variant("SSS_HF_images symlink loop", band_loop)  # skipping it would drop a band's images without a word
    variant("no band folders", lambda d: shutil.rmtree(d / "DATA"))
    return sec


# -- 3. XTF files ---------------------------------------------------------------------------------------

def make_xtf(tmp: Path) -> Path:
    """A short run near the pipe of the default scenario, recorded as XTF (``pipeinspect run --record xtf``)."""
    import yaml

    data = yaml.safe_load((ROOT / "scenarios" / "default.yaml").read_text())
    data["survey_area"] = {"north": 200.0, "east": -190.0, "bearing": 0.0, "length": 300.0, "width": 120.0}
    data["vehicle"]["start"], data["vehicle"]["start_heading"] = [200.0, -190.0], 0.0
    scenario = tmp / "near.yaml"
    scenario.write_text(yaml.safe_dump(data))
    verdict, code, err = in_child(cli(["run", str(scenario), "--record", "xtf", "--max-time", "60", "--no-images",
                                       "--quiet", "--out", str(tmp / "xtf_run")]), 300)
    if code != 0:
        raise SystemExit(f"could not record the XTF file to damage: {verdict}: {err[-500:]}")
    return tmp / "xtf_run" / "sidescan.xtf"


def xtf_section(tmp: Path, rng: random.Random) -> Section:
    import pyxtf

    sec = Section("xtf")
    good = make_xtf(tmp).read_bytes()
    F, CI, P, C = pyxtf.XTFFileHeader, pyxtf.XTFChanInfo, pyxtf.XTFPingHeader, pyxtf.XTFPingChanHeader
    ping_size = struct.unpack_from("<I", good, 1024 + P.NumBytesThisRecord.offset)[0]
    pings = (len(good) - 1024) // ping_size
    ns = (ping_size - 256 - 128) // 4
    n = 0

    def add(name: str, content: bytes | None, valid: bool | None = False, path: Path | None = None) -> None:
        nonlocal n
        n += 1
        f = path or tmp / f"x{n:03d}.xtf"
        if content is not None:
            f.write_bytes(content)
        sec.add(name, ["detector", "run", str(f), "--out", str(tmp / f"xout{n:03d}")], valid)

    def put(buf: bytearray, offset: int, fmt: str, *values: Any) -> bytearray:
        struct.pack_into(fmt, buf, offset, *values)
        return buf

    def every_ping(field_offset: int, fmt: str, value: Any, which: range | None = None) -> bytes:
        b = bytearray(good)
        for k in which if which is not None else range(pings):
            put(b, 1024 + k * ping_size + field_offset, fmt, value)
        return bytes(b)

    add("untouched", good, True)
    add("empty file", b"")
    add("not XTF (text)", b"hello, this is not a sonar file\n" * 100)
    add("not XTF (PNG)", b"\x89PNG\r\n\x1a\n" + bytes(rng.randrange(256) for _ in range(3000)))
    add("zeros", bytes(len(good) // 10))
    add("header only", good[:1024])
    add("half a header", good[:500])
    for cut in sorted(rng.sample(range(1, len(good)), 12)):
        add(f"truncated at {cut}", good[:cut], valid=cut >= 1024 + ping_size)
    for i in range(12):  # random bytes in the file header
        b = bytearray(good)
        for _ in range(4):
            b[rng.randrange(0, 1024)] = rng.randrange(256)
        add(f"file header flipped #{i}", bytes(b), None)
    for i in range(12):  # random bytes in a ping's headers
        b = bytearray(good)
        k = rng.randrange(pings)
        for _ in range(4):
            b[1024 + k * ping_size + rng.choice([rng.randrange(256), 256 + rng.randrange(64), 256 + 64 + 2 * ns + rng.randrange(64)])] = rng.randrange(256)
        add(f"ping {k} header flipped #{i}", bytes(b), None)
    for v in (0, 1, 3, 6, 7, 255, 65535):
        add(f"NumberOfSonarChannels {v}", bytes(put(bytearray(good), F.NumberOfSonarChannels.offset, "<H", v)),
            None if v in (3, 6) else False)  # more channel entries than used: the two typed port/stbd are read
    add("NumberOfBathymetryChannels 200", bytes(put(bytearray(good), F.NumberOfBathymetryChannels.offset, "<H", 200)))
    for v in (0, 1, 3, 4, 8, 255, 65535):
        b = bytearray(good)
        for ch in range(2):
            put(b, F.ChanInfo.offset + ch * 128 + CI.BytesPerSample.offset, "<H", v)
        add(f"BytesPerSample {v}", bytes(b))
    for v in (2, 3, 200):
        add(f"SampleFormat {v}", bytes(put(bytearray(good), F.ChanInfo.offset + CI.SampleFormat.offset, "<B", v)), None)
    add("channel types both port", bytes(put(bytearray(good), F.ChanInfo.offset + 128 + CI.TypeOfChannel.offset, "<B", 1)))
    add("FileFormat 0x7c", bytes(put(bytearray(good), F.FileFormat.offset, "<B", 0x7C)))
    for v in (0, 1, 3, 200, 65535):
        add(f"NumChansToFollow {v}", every_ping(P.NumChansToFollow.offset, "<H", v))
    for v in (0, 100, 2**31, 2**32 - 1):
        add(f"NumBytesThisRecord {v} (ping 3)", every_ping(P.NumBytesThisRecord.offset, "<I", v, range(3, 4)), None)
    for v in (0, 1, ns + 1, 10**6, 2**32 - 1):
        add(f"NumSamples {v} (every ping)", every_ping(256 + C.NumSamples.offset, "<I", v))
    add("NumSamples 0 (ping 5)", every_ping(256 + C.NumSamples.offset, "<I", 0, range(5, 6)), None)
    for v in (-32768, -2000, 2000, 32767):
        add(f"Weight {v}", every_ping(256 + C.Weight.offset, "<h", v))
    for v in (0.0, -50.0, NAN, INF, 1e38):
        b = every_ping(256 + C.SlantRange.offset, "<f", v)
        add(f"SlantRange {v} (both channels)", every_ping_on(b, 1024 + 256 + 64 + 2 * ns + C.SlantRange.offset,
                                                             ping_size, pings, "<f", v))
    for name, off, fmt in [("lat", P.SensorYcoordinate.offset, "<d"), ("lon", P.SensorXcoordinate.offset, "<d")]:
        for v in (NAN, INF, 1e300, 0.0):
            add(f"{name} {v}", every_ping(off, fmt, v), None if v == 0.0 else False)  # on the equator / meridian
        add(f"{name} NaN (ping 7 only)", every_ping(off, fmt, NAN, range(7, 8)))
    for name, off in [("heading", P.SensorHeading.offset), ("altitude", P.SensorPrimaryAltitude.offset),
                      ("depth", P.SensorDepth.offset), ("sound velocity", P.SoundVelocity.offset)]:
        for v in (NAN, INF, -1e30):  # -1e30: no altitude, depth, heading or speed of sound
            add(f"{name} {v}", every_ping(off, "<f", v), False)
        add(f"{name} NaN (ping 9 only)", every_ping(off, "<f", NAN, range(9, 10)))
    for name, off, fmt, v in [("month 13", P.Month.offset, "<B", 13), ("month 0", P.Month.offset, "<B", 0),
                              ("day 0", P.Day.offset, "<B", 0), ("day 40", P.Day.offset, "<B", 40),
                              ("hour 99", P.Hour.offset, "<B", 99), ("year 0", P.Year.offset, "<H", 0),
                              ("year 65535", P.Year.offset, "<H", 65535), ("hseconds 250", P.HSeconds.offset, "<B", 250)]:
        carry = None if name in ("hour 99", "hseconds 250") else False  # pyxtf carries an overflow into the next day/second
        add(f"time {name}", every_ping(off, fmt, v), carry)
        add(f"time {name} (ping 11 only)", every_ping(off, fmt, v, range(11, 12)), carry)
    # pings out of time order: the packets shuffled (read sorted by time), and one clock step back
    packets = [good[1024 + k * ping_size: 1024 + (k + 1) * ping_size] for k in range(pings)]
    shuffled = packets[:]
    rng.shuffle(shuffled)
    add("pings shuffled", good[:1024] + b"".join(shuffled), True)
    add("pings reversed", good[:1024] + b"".join(packets[::-1]), True)
    add("one ping an hour earlier", every_ping(P.Hour.offset, "<B", 23, range(20, 21)), True)
    add("all pings at one time", bytes(same_time(good, pings, ping_size, P)), True)
    add("range change mid-file", every_ping_on(every_ping_on(good, 1024 + 256 + C.SlantRange.offset, ping_size, pings, "<f", 80.0,
                                                             range(pings // 2, pings)),
                                               1024 + 256 + 64 + 2 * ns + C.SlantRange.offset, ping_size, pings, "<f", 80.0,
                                               range(pings // 2, pings)), True)
    add("a folder", None, path=tmp)
    add("missing", None, path=tmp / "nope.xtf")
    fifo = tmp / "fifo.xtf"
    os.mkfifo(fifo)
    add("a fifo", None, path=fifo)
    return sec


def every_ping_on(data: bytes, offset: int, size: int, count: int, fmt: str, value: Any, which: range | None = None) -> bytes:
    b = bytearray(data)
    for k in which if which is not None else range(count):
        struct.pack_into(fmt, b, offset + k * size, value)
    return bytes(b)


def same_time(good: bytes, pings: int, size: int, P: Any) -> bytearray:
    b = bytearray(good)
    first = good[1024 + P.Year.offset: 1024 + P.HSeconds.offset + 1]
    for k in range(pings):
        o = 1024 + k * size
        b[o + P.Year.offset: o + P.HSeconds.offset + 1] = first
    return b


# -- 4. --model files ------------------------------------------------------------------------------------

def onnx_models(tmp: Path) -> dict[str, Path]:
    """Graphs that load but are not the detector the metadata claims, and metadata that lies."""
    import onnx
    from onnx import TensorProto, helper

    def model(name: str, in_name: str, in_shape: list[Any], outs: list[tuple[str, list[Any]]],
              meta: dict[str, str]) -> Path:
        inp = helper.make_tensor_value_info(in_name, TensorProto.FLOAT, in_shape)
        nodes = [helper.make_node("Identity", [in_name], [o]) for o, _ in outs]
        outputs = [helper.make_tensor_value_info(o, TensorProto.FLOAT, s) for o, s in outs]
        g = helper.make_graph(nodes, name, [inp], outputs)
        m = helper.make_model(g, opset_imports=[helper.make_opsetid("", 13)])
        m.ir_version = 8
        for k, v in meta.items():
            entry = m.metadata_props.add()
            entry.key, entry.value = k, v
        p = tmp / f"{name}.onnx"
        onnx.save(m, str(p))
        return p

    meta = {"format": "pipeinspect-centernet-v1", "input_size": "[256, 256]", "stride": "8"}
    std = [("heat", ["B", 1, 256, 256]), ("peak", ["B", 1, 256, 256]), ("reg", ["B", 1, 256, 256])]
    return {
        "3-channel input": model("in3", "tile", ["B", 3, 256, 256], [(o, ["B", 3, 256, 256]) for o, _ in std], meta),
        "fixed 64x64 input": model("in64", "tile", [1, 1, 64, 64], [(o, [1, 1, 64, 64]) for o, _ in std], meta),
        "input named x": model("inx", "x", ["B", 1, 256, 256], std, meta),
        "outputs of the wrong shape": model("outs", "tile", ["B", 1, 256, 256], std, meta),
        "no reg output": model("noreg", "tile", ["B", 1, 256, 256], std[:2], meta),
        "input_size [0, 0]": model("size0", "tile", ["B", 1, "H", "W"], std, {**meta, "input_size": "[0, 0]"}),
        "input_size a word": model("sizew", "tile", ["B", 1, "H", "W"], std, {**meta, "input_size": "big"}),
        "input_size [256]": model("size1", "tile", ["B", 1, "H", "W"], std, {**meta, "input_size": "[256]"}),
        "input_size -8": model("sizeneg", "tile", ["B", 1, "H", "W"], std, {**meta, "input_size": "[-8, 256]"}),
        "stride 0": model("stride0", "tile", ["B", 1, 256, 256], std, {**meta, "stride": "0"}),
        "stride a word": model("stridew", "tile", ["B", 1, 256, 256], std, {**meta, "stride": "eight"}),
        "no stride": model("nostride", "tile", ["B", 1, 256, 256], std, {k: v for k, v in meta.items() if k != "stride"}),
    }


def model_section(tmp: Path, rng: random.Random) -> Section:
    from pipeinspect.perception.detector import default_model_path

    sec = Section("model")
    ds = tmp / "model_ds"
    make_dataset(ds)
    xtf = tmp / "xtf_run" / "sidescan.xtf"
    if not xtf.exists():
        xtf = make_xtf(tmp)
    shipped = default_model_path().read_bytes()
    files: dict[str, Path] = {}
    for name, content in [("empty", b""), ("text", b"not a model\n" * 50), ("garbage", bytes(rng.randrange(256) for _ in range(5000))),
                          ("truncated shipped model", shipped[: len(shipped) // 2]), ("a JSON file", b'{"format": "onnx"}')]:
        p = tmp / f"model_{name.replace(' ', '_')}.onnx"
        p.write_bytes(content)
        files[name] = p
    files["a folder"] = tmp
    files["missing"] = tmp / "nope.onnx"
    files.update(onnx_models(tmp))
    scenario = tmp / "near.yaml"
    files["the shipped model"] = default_model_path()
    for name, path in files.items():
        ok = name == "the shipped model"
        sec.add(f"eval --model {name}", ["detector", "eval", "--data", str(ds), "--model", str(path), "--json"], ok)
        sec.add(f"run FILE --model {name}", ["detector", "run", str(xtf), "--model", str(path), "--out", str(tmp / "mout")], ok)
        sec.add(f"run --perception detector --model {name}",
                ["run", str(scenario), "--perception", "detector", "--model", str(path), "--max-time", "20",
                 "--no-images", "--quiet", "--out", str(tmp / f"mrun_{len(sec.cases)}")], ok)
    for name in ("garbage", "3-channel input", "no reg output", "a folder"):
        sec.add(f"eval --yolox --model {name}", ["detector", "eval", "--data", str(ds), "--yolox", "--model", str(files[name]),
                                                 "--input-size", "256", "256", "--json"])
    return sec


# -- 5. verify's files -------------------------------------------------------------------------------------

def verify_section(tmp: Path, rng: random.Random) -> Section:
    sec = Section("verify")
    base = ["verify", "--toy", "--code-ticks", "0", "--no-replay", "--json"]
    n = 0

    def write(content: bytes | str) -> Path:
        nonlocal n
        n += 1
        p = tmp / f"v{n:03d}"
        p.write_bytes(content.encode() if isinstance(content, str) else content)
        return p

    props: list[tuple[str, bytes | str]] = [
        ("empty", ""), ("binary", bytes(range(256))), ("latin-1", "p: G(caf\xe9)".encode("latin-1")),
        ("utf-16", "p: G(true)\n".encode("utf-16")), ("NUL", "p: G(tr\x00ue)\n"), ("garbage", "}{)(*&^%$#@!\n"),
        ("no formula", "p:\n"), ("no name", ": G(true)\n"), ("unknown atom", "p: G(noSuchThing)\n"),
        ("deep parens", "p: " + "(" * 50000 + "true" + ")" * 50000 + "\n"), ("deep negation", "p: " + "!" * 100000 + "true\n"),
        ("long chain", "p: " + " & ".join(["true"] * 50000) + "\n"), ("duplicate names", "p: G(true)\np: F(true)\n"),
        ("huge number", "p: G(x = " + "9" * 5000 + ")\n"), ("one huge line", "p: G(" + "a" * 2_000_000 + ")\n"),
        ("unbalanced", "p: G((true)\n"), ("operators only", "p: -> -> U U\n"),
    ]
    for name, content in props:
        sec.add(f"--properties {name}", [*base, "--properties", str(write(content))])
    sec.add("--properties a folder", [*base, "--properties", str(tmp)])
    sec.add("--properties missing", [*base, "--properties", str(tmp / "nope.ltl")])
    sec.add("--properties a fifo", [*base, "--properties", str(tmp / "fifo.ltl")], limit=20)
    os.mkfifo(tmp / "fifo.ltl") if not (tmp / "fifo.ltl").exists() else None
    prob = ["verify", "--probabilistic"]
    pctl_good = (ROOT / "properties" / "mission.pctl").read_text()
    for name, content in [("empty", ""), ("binary", bytes(range(256))), ("garbage", "label = = \n}{\n"),
                          ("label only", "label x = failsafeFired\n"), ("unknown label", 'p: P=? [F "nosuch"]\n'),
                          ("truncated", pctl_good[: len(pctl_good) // 2]), ("deep", "p: P=? [F " + "(" * 20000 + "true" + ")" * 20000 + "]\n"),
                          ("NUL", pctl_good.replace("label", "la\x00bel", 1))]:
        sec.add(f"--pctl {name}", [*prob, "--pctl", str(write(content))])
    sec.add("--pctl a folder", [*prob, "--pctl", str(tmp)])
    import yaml

    rates_good = tmp / "rates_good.yaml"
    in_child(lambda: _write_rates(rates_good), 120)
    rates: dict[str, Any] = yaml.safe_load(rates_good.read_text()) if rates_good.exists() else {}
    first_input = next(iter(rates.get("inputs", {})), None)

    def rates_with(fn: Callable[[dict[str, Any]], None]) -> str:
        import copy

        d = copy.deepcopy(rates)
        fn(d)
        return yaml.safe_dump(d)

    rate_cases: list[tuple[str, bytes | str]] = [
        ("empty", ""), ("binary", bytes(range(256))), ("a list", "- 1\n"), ("garbage", "inputs: [\n"),
        ("tick_s NaN", rates_with(lambda d: d.update(tick_s=NAN))), ("tick_s 0", rates_with(lambda d: d.update(tick_s=0))),
        ("inputs a list", rates_with(lambda d: d.update(inputs=[1]))),
        ("outcomes weight -1", rates_with(lambda d: [w.update({k: -1.0 for k in w}) for w in d.get("outcomes", {}).values()])),
        ("outcomes weight NaN", rates_with(lambda d: [w.update({k: NAN for k in w}) for w in d.get("outcomes", {}).values()])),
        ("power_w a word", rates_with(lambda d: d.update(power_w={"*/*/*": "lots"}))),
        ("timers wrong", rates_with(lambda d: d.update(timers={"x": 5}))),
        ("timer_stages 0", rates_with(lambda d: d.update(timer_stages=0))),
        ("timer_stages 10**7", rates_with(lambda d: d.update(timer_stages=10**7))),
    ]
    if first_input is not None:
        ctx = next(iter(rates["inputs"][first_input]))
        for label, value in [("NaN", NAN), ("2", 2.0), ("-1", -1.0), ("a word", "often")]:
            rate_cases.append((f"rise {label}", rates_with(lambda d, v=value: d["inputs"][first_input][ctx].update(rise=v))))
        rate_cases.append(("unknown input", rates_with(lambda d: d["inputs"].update(noSuchInput=d["inputs"][first_input]))))
        rate_cases.append(("no stay", rates_with(lambda d: d["inputs"][first_input][ctx].pop("stay"))))
    for name, content in rate_cases:
        sec.add(f"--rates {name}", [*prob, "--scenario", "default", "--rates", str(write(content))],
                None if name == "unknown input" else False, limit=120)  # an input the tree lacks: unused
    for name, content in [("empty", ""), ("binary", bytes(range(256))), ("a list", "- 1\n"), ("keys missing", "spec: x\n"),
                          ("runs a word", "spec: smoke\nruns: many\nclasses: {}\n"),
                          ("classes a list", "spec: smoke\nruns: 3\nclasses: [1]\n")]:
        sec.add(f"--calibration {name}", [*prob, "--campaign", "smoke", "--draws", "2", "--calibration", str(write(content))],
                limit=120)
    for name, content in [("binary", bytes(range(256))), ("empty", ""), ("a list", "- 1\n")]:
        p = write(content)
        sec.add(f"--scenario {name}", [*prob, "--scenario", str(p)])
        sec.add(f"--campaign {name}", [*prob, "--campaign", str(p)])
    return sec


def _write_rates(path: Path) -> int:
    from pipeinspect import resources
    from pipeinspect.config.loader import load_scenario
    from pipeinspect.mission.rates import rates_from_scenario

    rates_from_scenario(load_scenario(resources.scenario("default"))).write(path)
    return 0


# -- 6. resuming folders -------------------------------------------------------------------------------------

def resume_section(tmp: Path, rng: random.Random) -> Section:
    sec = Section("resume")
    damages: list[tuple[str, bytes]] = [("empty", b""), ("not JSON", b"{"), ("binary", bytes(range(256))), ("a list", b"[1, 2]"),
                                        ("null", b"null"), ("a number", b"7"), ("digest a list", b'{"digest": [1], "seed": {}}'),
                                        ("deep", b"[" * 100000 + b"]" * 100000)]
    for name, content in damages:
        d = tmp / f"eval_{len(sec.cases)}"
        d.mkdir()
        (d / "evaluation.json").write_bytes(content)
        sec.add(f"evaluate: evaluation.json {name}",
                ["evaluate", str(ROOT / "scenarios" / "default.yaml"), "--seeds", "1", "--max-time", "5", "--no-baseline",
                 "--workers", "1", "--quiet", "--out", str(d)], limit=120)
    d = tmp / "eval_dir"
    (d / "evaluation.json").mkdir(parents=True)
    sec.add("evaluate: evaluation.json a folder", ["evaluate", str(ROOT / "scenarios" / "default.yaml"), "--seeds", "1",
                                                   "--max-time", "5", "--no-baseline", "--workers", "1", "--quiet", "--out", str(d)])
    for name, content in damages:
        d = tmp / f"camp_{len(sec.cases)}"
        d.mkdir()
        (d / "campaign.json").write_bytes(content)
        sec.add(f"campaign: campaign.json {name}", ["campaign", "smoke", "--runs", "1", "--workers", "1", "--quiet", "--out", str(d)],
                limit=120)
    d = tmp / "camp_dir"
    (d / "campaign.json").mkdir(parents=True)
    sec.add("campaign: campaign.json a folder", ["campaign", "smoke", "--runs", "1", "--workers", "1", "--quiet", "--out", str(d)])
    for name, content in [("binary", bytes(range(256))), ("foreign header", b"a,b,c\n1,2,3\n"), ("NUL", b"\x00" * 100)]:
        d = tmp / f"campres_{len(sec.cases)}"
        d.mkdir()
        (d / "results.csv").write_bytes(content)
        sec.add(f"campaign: results.csv {name}", ["campaign", "smoke", "--runs", "1", "--workers", "1", "--quiet", "--out", str(d)],
                limit=120)
    return sec


SECTIONS: dict[str, Callable[[Path, random.Random], Section]] = {
    "dataset": dataset_section, "subpipe": subpipe_section, "xtf": xtf_section, "model": model_section,
    "verify": verify_section, "resume": resume_section,
}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--section", default=",".join(SECTIONS), help="comma list of " + ", ".join(SECTIONS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--limit", type=float, default=60.0, help="wall seconds per case")
    ap.add_argument("--report", default=None, help="write one JSON line per case here")
    ap.add_argument("-v", "--verbose", action="store_true", help="print every case, not only the unexpected")
    args = ap.parse_args()
    names = [s.strip() for s in args.section.split(",") if s.strip()]
    unknown = [s for s in names if s not in SECTIONS]
    if unknown:
        ap.error(f"--section: unknown {unknown}; expected {', '.join(SECTIONS)}")
    os.environ.pop("PIPEINSPECT_DEBUG", None)
    import pipeinspect.cli  # noqa: F401 - imported once, before the forks

    rng = random.Random(args.seed)
    t0 = time.monotonic()
    results: dict[str, Counter[str]] = {}
    report = open(args.report, "w") if args.report else None  # noqa: SIM115
    with tempfile.TemporaryDirectory(prefix="hostile_files_") as tmp_name:
        tmp = Path(tmp_name)
        for name in names:
            sub = tmp / name
            sub.mkdir()
            if name == "model":  # the XTF of the xtf section, and the scenario it flew
                for f in ("near.yaml",):
                    if (tmp / "xtf" / f).exists():
                        shutil.copy(tmp / "xtf" / f, sub / f)
                if (tmp / "xtf" / "xtf_run").exists():
                    shutil.copytree(tmp / "xtf" / "xtf_run", sub / "xtf_run")
            results[name] = run_section(SECTIONS[name](sub, rng), args.limit, report, args.verbose)
    if report is not None:
        report.close()
    print(f"\nsummary ({time.monotonic() - t0:.0f} s):")
    bad = 0
    for name, c in results.items():
        print(f"  {name}: " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
        bad += sum(v for k, v in c.items() if k not in ("clean error", "valid run", "tolerated"))
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
