"""SubPipe-layout loading, netpbm, YOLO/COCO labels and the AP metric, on fixtures written here."""

from __future__ import annotations

import json
import os
import re
from pathlib import Path

import numpy as np
import pytest

from pipeinspect.cli import main
from pipeinspect.perception.boxes import Box, nms
from pipeinspect.perception.tiles import area_resize, make_tile
from pipeinspect.training.evaluate import average_precision
from pipeinspect.training.labels import LabelError, read_yolo, read_yolo_clipped
from pipeinspect.training.netpbm import NetpbmError, read_netpbm, write_pgm
from pipeinspect.training.subpipe import SubPipeError, axis_starts, crop_boxes, read_subpipe


def same(a: np.ndarray, b: list[list[float]]) -> bool:
    return np.shape(a) == np.shape(b) and bool(np.allclose(a, b))


def write_p4(path: Path, bits: np.ndarray) -> None:
    h, w = bits.shape
    path.write_bytes(b"P4\n# bitmap\n%d %d\n" % (w, h) + np.packbits(bits.astype(np.uint8), axis=1).tobytes())


def band_dirs(root: Path, chunk: str, band: str) -> tuple[Path, Path, Path]:
    """SubPipe's published layout: DATA/<chunk>/SSS_<band>_images/{Image, YOLO_Annotation, COCO_Annotation}."""
    base = root / "DATA" / chunk / f"SSS_{band}_images"
    dirs = (base / "Image", base / "YOLO_Annotation", base / "COCO_Annotation")
    for d in dirs:
        d.mkdir(parents=True, exist_ok=True)
    return dirs


def make_subpipe(root: Path) -> None:
    """Chunk0 HF (40×10, YOLO labels), Chunk1 LF (20×8 bitmap, COCO labels only): both sides in one image."""
    img, yolo, coco_dir = band_dirs(root, "Chunk0", "HF")
    cols = np.tile(np.arange(40, dtype=np.uint8) * 5, (10, 1))  # value = 5 × column: sides are recognisable
    write_pgm(img / "1000.pbm", cols)
    # starboard box x 28…32 (side x 8…12), y 3…7; a box over the nadir x 16…24 → 4 px on each side
    (yolo / "1000.txt").write_text("0 0.75 0.5 0.1 0.4\n0 0.5 0.5 0.2 0.2\n")
    write_pgm(img / "1001.pbm", cols)  # no YOLO file: no pipe
    img, _, coco_dir = band_dirs(root, "Chunk1", "LF")
    (img.parent / "YOLO_Annotation").rmdir()
    bits = np.zeros((8, 20), bool)
    bits[2:4, 3:9] = True
    write_p4(img / "2000.pbm", bits)
    coco = {"images": [{"id": 7, "file_name": "2000.pbm", "width": 20, "height": 8}],
            "annotations": [{"id": 1, "image_id": 7, "category_id": 1, "bbox": [3, 2, 6, 2]}],
            "categories": [{"id": 1, "name": "pipeline"}]}
    (coco_dir / "coco_format.json").write_text(json.dumps(coco))


def test_subpipe_layout_splits_sides_and_maps_labels(tmp_path: Path) -> None:
    make_subpipe(tmp_path)
    data = read_subpipe(tmp_path)
    tiles = {t.name: t for t in data}
    assert set(tiles) == {f"DATA/{c}/{s}" for c in ("Chunk0/HF/1000", "Chunk0/HF/1001", "Chunk1/LF/2000")
                          for s in ("port", "starboard")}
    port, stbd = tiles["DATA/Chunk0/HF/1000/port"], tiles["DATA/Chunk0/HF/1000/starboard"]
    assert port.image.shape == stbd.image.shape == (10, 20)
    # nadir at column 0 on both sides: port is mirrored (column 0 = image column 19), starboard starts at 20
    assert port.image[0, :3].tolist() == [95, 90, 85] and stbd.image[0, :3].tolist() == [100, 105, 110]
    assert same(stbd.boxes, [[8.0, 3.0, 12.0, 7.0], [0.0, 4.0, 4.0, 6.0]])
    assert same(port.boxes, [[0.0, 4.0, 4.0, 6.0]])
    assert tiles["DATA/Chunk0/HF/1001/port"].boxes.shape == (0, 4)
    lf_port = tiles["DATA/Chunk1/LF/2000/port"]  # COCO box x 3…9 on the port half (10 px) → side x 1…7
    assert lf_port.boxes.tolist() == [[1.0, 2.0, 7.0, 4.0]]
    assert lf_port.image[2, 1] == 0 and lf_port.image[0, 0] == 255  # P4: 1 = black
    assert data.summary()["boxes_per_label_source"] == {"yolo": 2, "coco": 1}
    assert [t.name for t in read_subpipe(tmp_path, bands=("LF",))][0] == "DATA/Chunk1/LF/2000/port"
    # a chunk or one band folder works as the root too
    assert len(read_subpipe(tmp_path / "DATA" / "Chunk1" / "SSS_LF_images")) == 2


def test_subpipe_tiles_cut_sides_and_keep_boxes_that_show(tmp_path: Path) -> None:
    make_subpipe(tmp_path)
    data = read_subpipe(tmp_path, bands=("HF",), tile=(10, 8))
    names = [t.name for t in data if t.name.startswith("DATA/Chunk0/HF/1000/starboard")]
    assert names == [f"DATA/Chunk0/HF/1000/starboard/r0c{c}" for c in (0, 6, 12)]  # 20 columns, 3 tiles of 8
    by = {t.name.rsplit("/", 1)[1]: t for t in data if t.name.startswith("DATA/Chunk0/HF/1000/starboard")}
    assert by["r0c0"].image.shape == (10, 8)
    assert same(by["r0c0"].boxes, [[0.0, 4.0, 4.0, 6.0]])  # box x 8…12 shows 0 px: dropped
    assert same(by["r0c6"].boxes, [[2.0, 3.0, 6.0, 7.0]])
    assert by["r0c12"].boxes.shape == (0, 4)
    assert axis_starts(20, 8) == [0, 6, 12] and axis_starts(5, 8) == [0]
    boxes, dropped = crop_boxes(np.array([[0.0, 0, 10, 100], [7.5, 0, 9.5, 2]]), 0, 0, 8, 8, 0.5)
    assert boxes.tolist() == [[0.0, 0.0, 8.0, 8.0]] and dropped == 1  # long box kept, a corner dropped


def test_labels_a_hair_outside_are_clipped_and_counted(tmp_path: Path) -> None:
    make_subpipe(tmp_path)
    label = tmp_path / "DATA/Chunk0/SSS_HF_images/YOLO_Annotation/1000.txt"
    label.write_text("0 0.5 0.5 1.000001 0.2\n0 0.25 0.5 0.1 0.2\n")
    data = read_subpipe(tmp_path, bands=("HF",))
    assert data.clipped == 1
    tiles = {t.name: t for t in data}
    assert same(tiles["DATA/Chunk0/HF/1000/starboard"].boxes, [[0.0, 4.0, 20.0, 6.0]])
    assert same(tiles["DATA/Chunk0/HF/1000/port"].boxes, [[0.0, 4.0, 20.0, 6.0],
                                                                               [8.0, 4.0, 12.0, 6.0]])
    label.write_text("0 0.5 0.5 1.2 0.2\n")  # far outside: a real error
    with pytest.raises(SubPipeError, match=r"1000\.txt:1: values must be normalised"):
        read_subpipe(tmp_path, bands=("HF",))


def test_every_loader_problem_is_collected(tmp_path: Path) -> None:
    make_subpipe(tmp_path)
    hf = tmp_path / "DATA/Chunk0/SSS_HF_images"
    (hf / "YOLO_Annotation" / "1000.txt").write_text("0 0.5 0.25 0.2 0.5\n0 0.5 0.5 0.1\n")
    (hf / "Image" / "1001.pbm").write_bytes(b"P6\n1 1\n255\nabc")
    (tmp_path / "DATA/Chunk2/SSS_HF_images").mkdir(parents=True)
    with pytest.raises(SubPipeError) as info:
        read_subpipe(tmp_path)
    problems = info.value.problems
    assert len(problems) == 3
    assert any(re.search(r"1000\.txt:2: expected 'class cx cy w h'", p) for p in problems)
    assert any("1001.pbm: not a netpbm grey/bit image" in p for p in problems)
    assert any("Chunk2/SSS_HF_images: no Image/ folder" in p for p in problems)
    (hf / "Image" / "1001.pbm").unlink()
    (hf / "Image" / "1001.pbm").symlink_to(hf / "Image" / "1001.pbm")  # an image's name on a link loop
    (hf / "Image" / "1002.pbm").mkdir()  # … and on a folder
    with pytest.raises(SubPipeError) as info:
        read_subpipe(tmp_path)
    assert any("1001.pbm: a symlink loop, not an image file" in p for p in info.value.problems)
    assert any("1002.pbm: a folder, not an image file" in p for p in info.value.problems)
    (hf / "Image" / "1001.pbm").unlink()
    (hf / "Image" / "1002.pbm").rmdir()
    (tmp_path / "other").mkdir()
    loop = tmp_path / "other/Chunk3/SSS_HF_images"  # a link to itself is no folder, but not nothing either
    loop.parent.mkdir()
    loop.symlink_to(loop)
    with pytest.raises(SubPipeError, match=re.escape(f"{loop}: a symlink loop, not a folder")):
        read_subpipe(tmp_path / "other")
    loop.unlink()
    with pytest.raises(SubPipeError, match="no SSS_HF_images or SSS_LF_images folder"):
        read_subpipe(tmp_path / "other")
    with pytest.raises(SubPipeError, match="missing: not a folder"):
        read_subpipe(tmp_path / "missing")


def test_cli_reports_a_loader_problem_as_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    make_subpipe(tmp_path)
    (tmp_path / "DATA/Chunk1/SSS_LF_images/COCO_Annotation/coco_format.json").write_text("{not json")
    assert main(["detector", "eval", "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --data ") and "coco_format.json: not a COCO" in err[0]
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["detector", "eval", "--data", str(empty)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no SSS_HF_images or SSS_LF_images folder" in err[0]


def test_coco_labels_can_be_chosen_and_a_truncated_image_fails_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    make_subpipe(tmp_path)
    coco = {"images": [{"id": 1, "file_name": "1000.pbm", "width": 40, "height": 10}],
            "annotations": [{"id": 1, "image_id": 1, "category_id": 1, "bbox": [30, 1, 4, 2]}], "categories": []}
    (tmp_path / "DATA/Chunk0/SSS_HF_images/COCO_Annotation/coco_format.json").write_text(json.dumps(coco))
    tiles = {t.name: t for t in read_subpipe(tmp_path, bands=("HF",), labels="coco")}
    assert same(tiles["DATA/Chunk0/HF/1000/starboard"].boxes, [[10.0, 1.0, 14.0, 3.0]])
    assert tiles["DATA/Chunk0/HF/1000/port"].boxes.shape == (0, 4)
    img = tmp_path / "DATA/Chunk0/SSS_HF_images/Image/1001.pbm"
    img.write_bytes(img.read_bytes()[:-50])  # header fine, pixels short: found when the tile is decoded
    data = read_subpipe(tmp_path, bands=("HF",))
    with pytest.raises(SubPipeError, match="1001.pbm: not a readable netpbm image"):
        [t.image for t in data]
    assert main(["detector", "eval", "--data", str(tmp_path), "--bands", "HF"]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("subpipe: ")]
    assert len(err) == 1 and err[0].startswith("error: --data") and "1001.pbm" in err[0]


def test_cli_evaluates_a_subpipe_tree(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    make_subpipe(tmp_path)
    assert main(["detector", "eval", "--data", str(tmp_path), "--bands", "HF", "--json"]) == 0
    out = capsys.readouterr()
    res = json.loads(out.out)
    assert res["tiles"] == 4 and res["objects"] == 3
    assert '"labels_clipped": 0' in out.err


def test_yolo_reader_errors_name_file_and_line(tmp_path: Path) -> None:
    bad = tmp_path / "0001.txt"
    bad.write_text("0 0.5 x 0.2 0.5\n")
    with pytest.raises(LabelError, match=r"0001\.txt:1: non-numeric"):
        read_yolo(bad, 100, 40)
    bad.write_text("0 1.5 0.5 0.2 0.5\n")
    with pytest.raises(LabelError, match=r"0001\.txt:1: values must be normalised"):
        read_yolo(bad, 100, 40)
    bad.write_text("0 1.000001 0.5 0.2 0.5\n")  # the strict reader (pipeinspect datasets) refuses a hair out
    with pytest.raises(LabelError):
        read_yolo(bad, 100, 40)
    boxes, clipped = read_yolo_clipped(bad, 100, 40)
    assert clipped == 1 and same(boxes, [[90.0, 10.0, 100.0, 30.0]])
    for cls in ("1e20", "0.5", "nan", "-1", "+0", "1_0", "\u0663"):  # int() takes the last three
        bad.write_text(f"0 0.5 0.5 0.1 0.1\n{cls} 0.5 0.5 0.2 0.5\n")
        with pytest.raises(LabelError, match=r"0001\.txt:2: class id must be a non-negative integer"):
            read_yolo_clipped(bad, 100, 40)
    bad.write_text("99999999999999999999 0.5 0.5 0.2 0.5\n")  # a class id of any size is a class id
    assert len(read_yolo(bad, 100, 40)) == 1


def test_netpbm_round_trip_and_errors(tmp_path: Path) -> None:
    img = np.arange(60, dtype=np.uint8).reshape(6, 10)
    write_pgm(tmp_path / "a.pgm", img)
    assert (tmp_path / "a.pgm").read_bytes()[:2] == b"P5"
    assert np.array_equal(read_netpbm(tmp_path / "a.pgm"), img)
    (tmp_path / "b.pgm").write_bytes(b"P2\n2 2\n15\n0 5 10 15\n")
    assert read_netpbm(tmp_path / "b.pgm").tolist() == [[0, 85], [170, 255]]
    (tmp_path / "d.pbm").write_bytes(b"P5\n2 1\n65535\n\x00\x00\xff\xff")  # 16-bit
    assert read_netpbm(tmp_path / "d.pbm").tolist() == [[0, 255]]
    (tmp_path / "e.pbm").write_bytes(b"P1\n3 1\n1 0 1\n")
    assert read_netpbm(tmp_path / "e.pbm").tolist() == [[0, 255, 0]]
    (tmp_path / "c.pbm").write_bytes(b"P6\n1 1\n255\nabc")
    with pytest.raises(NetpbmError, match="c.pbm"):
        read_netpbm(tmp_path / "c.pbm")
    (tmp_path / "f.pbm").write_bytes(b"P5\n4 4\n255\nab")  # truncated
    with pytest.raises(NetpbmError, match="f.pbm: not a readable"):
        read_netpbm(tmp_path / "f.pbm")


def test_area_resize_is_an_exact_area_average() -> None:
    a = np.arange(12, dtype=float).reshape(3, 4)
    assert area_resize(a, 3, 2).tolist() == [[0.5, 2.5], [4.5, 6.5], [8.5, 10.5]]
    # 3 → 2 columns: each output averages 1.5 input columns
    assert area_resize(np.array([[0.0, 3.0, 6.0]]), 1, 2)[0].tolist() == pytest.approx([1.0, 5.0])
    assert area_resize(a, 6, 8).mean() == pytest.approx(a.mean())
    assert make_tile(np.full((10, 20), 0.5, np.float32), (4, 4)).tolist() == [[128] * 4] * 4


def test_average_precision_known_answer() -> None:
    gts = [np.array([[0, 0, 10, 10], [20, 20, 30, 30]], float), np.zeros((0, 4))]
    preds = [
        [Box(0, 0, 10, 10, 0.9), Box(50, 50, 60, 60, 0.8), Box(21, 20, 30, 30, 0.7)],
        [Box(0, 0, 5, 5, 0.95)],
    ]
    ap, recall, precision = average_precision(preds, gts)
    # ranked: FP(0.95), TP(0.9), FP(0.8), TP(0.7) → precision 0, 1/2, 1/3, 1/2 at recall 0, .5, .5, 1
    assert recall.tolist() == [0.0, 0.5, 0.5, 1.0]
    assert precision.tolist() == pytest.approx([0.0, 0.5, 1 / 3, 0.5])
    assert ap == pytest.approx(0.5)
    perfect, _, _ = average_precision([[Box(0, 0, 10, 10, 0.5)]], [np.array([[0, 0, 10, 10.0]])])
    assert perfect == 1.0


def test_nms_keeps_the_best_of_overlapping_boxes() -> None:
    boxes = np.array([[0, 0, 10, 10], [1, 0, 11, 10], [20, 0, 30, 10]], float)
    assert nms(boxes, np.array([0.5, 0.9, 0.7]), 0.5).tolist() == [1, 2]


def make_dataset(root: Path) -> None:
    """A pipeinspect dataset of two 32×32 tiles, one box with its sonar metadata, as write_dataset writes it."""
    from pipeinspect.training.dataset import write_dataset
    from pipeinspect.training.labels import LabeledTile

    sonar = {"range": 50.0, "samples_per_side": 500, "window_pings": 256, "altitude": 5.0, "m_per_ping": 0.15,
             "side": "port", "two_sided": False}
    boxed = sonar | {"box_theta": [0.1], "box_crossing_deg": [30.0], "box_burial": [0.0],
                     "box_ground_range": [20.0], "box_rel_bearing": [0.5], "box_side": ["port"]}
    empty = sonar | {k: [] for k in ("box_theta", "box_crossing_deg", "box_burial", "box_ground_range",
                                     "box_rel_bearing", "box_side")}
    img = np.full((32, 32), 40, np.uint8)
    write_dataset([LabeledTile("a", img, np.array([[4.0, 4.0, 20.0, 12.0]]), boxed),
                   LabeledTile("b", img, np.zeros((0, 4)), empty)], root)


def _coco_with(root: Path, edit: object) -> None:
    doc = json.loads((root / "annotations.json").read_text())
    edit(doc)  # type: ignore[operator]
    (root / "annotations.json").write_text(json.dumps(doc))


def _replace_with_fifo(path: Path) -> None:
    path.unlink()
    os.mkfifo(path)  # reading it would block: the reader must refuse it without opening it


@pytest.mark.parametrize("name, damage, expected", [
    ("truncated image", lambda d: (d / "images/a.pgm").write_bytes(b"P5\n32 32\n255\nab"), r"a\.pgm: not a readable netpbm"),
    ("image bomb", lambda d: (d / "images/a.pgm").write_bytes(b"P5\n100000 100000\n255\n"), r"a\.pgm: the header claims too many pixels"),
    ("label NaN", lambda d: (d / "labels/a.txt").write_text("0 nan 0.5 0.1 0.1\n"), r"a\.txt:1: values must be normalised"),
    ("label class 1e20", lambda d: (d / "labels/a.txt").write_text("1e20 0.5 0.5 0.1 0.1\n"),
     r"a\.txt:1: class id must be a non-negative integer \(0, 1, \.\.\.\), got '1e20'"),
    ("label class -1", lambda d: (d / "labels/a.txt").write_text("-1 0.5 0.5 0.1 0.1\n"), r"a\.txt:1: class id must be"),
    ("annotations.json a fifo", lambda d: _replace_with_fifo(d / "annotations.json"),
     r"annotations\.json: a fifo, not a regular file \(expected the dataset's COCO JSON file\)"),
    ("annotations.json a folder", lambda d: ((d / "annotations.json").unlink(), (d / "annotations.json").mkdir()),
     r"annotations\.json: a folder, not a regular file"),
    ("annotations.json a symlink loop", lambda d: ((d / "annotations.json").unlink(),
                                                   (d / "annotations.json").symlink_to(d / "annotations.json")),
     r"annotations\.json: a symlink loop, not a regular file"),
    ("not JSON", lambda d: (d / "annotations.json").write_text("{"), r"annotations\.json: not a COCO detection file"),
    ("a list", lambda d: (d / "annotations.json").write_text("[]"), r"expected a JSON object with an 'images' list"),
    ("no file_name", lambda d: _coco_with(d, lambda c: c["images"][0].pop("file_name")), r"images\[0\]: 'file_name' must be"),
    ("id a word", lambda d: _coco_with(d, lambda c: c["images"][0].update(id="abc")), r"images\[0\]: 'id' must be an integer"),
    ("duplicate ids", lambda d: _coco_with(d, lambda c: c["images"][1].update(id=1)), r"images\[1\]: id 1 is used twice"),
    ("duplicate file", lambda d: _coco_with(d, lambda c: c["images"][1].update(file_name="images/a.pgm")), "listed twice"),
    ("bbox 3 long", lambda d: _coco_with(d, lambda c: c["annotations"][0].update(bbox=[1, 2, 3])), r"'bbox' must be \[x, y, w, h\]"),
    ("outside", lambda d: _coco_with(d, lambda c: c["images"][0].update(file_name="../../etc/hostname")), "inside the dataset folder"),
    ("sonar a list", lambda d: _coco_with(d, lambda c: c["images"][0].update(sonar=[1, 2])), "'sonar' must be an object"),
    ("sonar range a word", lambda d: _coco_with(d, lambda c: c["images"][0]["sonar"].update(range="far")), "sonar.range must be a positive"),
    ("samples 0", lambda d: _coco_with(d, lambda c: c["images"][0]["sonar"].update(samples_per_side=0)), "sonar.samples_per_side"),
    ("box list too short", lambda d: (d / "labels/a.txt").write_text("0 0.5 0.5 0.1 0.1\n0 0.2 0.2 0.1 0.1\n"),
     r"sonar\.box_theta must be a list with one entry per label box \(2\)"),
    ("box value a word", lambda d: _coco_with(d, lambda c: c["images"][0]["sonar"].update(box_crossing_deg=["steep"])),
     "sonar.box_crossing_deg must hold finite numbers"),
])
def test_a_damaged_dataset_is_one_error_line_naming_the_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, damage: object, expected: str,
) -> None:
    make_dataset(tmp_path)
    damage(tmp_path)  # type: ignore[operator]
    assert main(["detector", "eval", "--data", str(tmp_path), "--json"]) == 2, name
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: --data {tmp_path}: ") and re.search(expected, err[0]), err


def test_a_header_claiming_too_many_pixels_is_refused_before_decoding(tmp_path: Path) -> None:
    bomb = tmp_path / "bomb.pbm"
    bomb.write_bytes(b"P5\n20000 20000\n255\n" + bytes(100))
    with pytest.raises(NetpbmError, match="bomb.pbm: the header claims too many pixels"):
        read_netpbm(bomb)
    make_subpipe(tmp_path / "sp")
    (tmp_path / "sp/DATA/Chunk0/SSS_HF_images/Image/1001.pbm").write_bytes(bomb.read_bytes())
    with pytest.raises(SubPipeError, match="1001.pbm: the header claims too many pixels"):
        read_subpipe(tmp_path / "sp")


@pytest.mark.parametrize("entry, expected", [
    ({"width": "wide"}, "'width' must be a positive integer"), ({"height": float("nan")}, "'height' must be a positive integer"),
    ({"file_name": None}, "'file_name' must be a non-empty string"),
])
def test_subpipe_coco_entries_of_the_wrong_type_are_loader_problems(tmp_path: Path, entry: dict[str, object],
                                                                    expected: str) -> None:
    make_subpipe(tmp_path)
    path = tmp_path / "DATA/Chunk1/SSS_LF_images/COCO_Annotation/coco_format.json"
    doc = json.loads(path.read_text())
    doc["images"][0].update(entry)
    path.write_text(json.dumps(doc))
    with pytest.raises(SubPipeError, match=re.escape(expected)):
        read_subpipe(tmp_path)
