"""``--model``: a run and an evaluation fly the detector model asked for, and say which one (file + digest)."""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import onnx
import pytest
import yaml
from onnx import TensorProto, helper

from pipeinspect import resources
from pipeinspect.cli import build_parser, main, run_options
from pipeinspect.config.errors import ConfigError
from pipeinspect.config.loader import load_scenario
from pipeinspect.mission.options import RunOptions
from pipeinspect.mission.run import run_mission
from pipeinspect.perception.detector import default_model_path

CANDIDATE = resources.model_file("pipe_detector_dr_v3.onnx")  # a shipped model other than the default


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()[:16]


def _args(*argv: str):
    return build_parser().parse_args(["run", "default", *argv])


def test_model_flag_becomes_the_option(tmp_path: Path) -> None:
    model = shutil.copy(CANDIDATE, tmp_path / "m.onnx")
    assert run_options(_args("--model", str(model))).detector_model == Path(model).resolve()
    assert run_options(_args()).detector_model is None


def test_model_with_the_oracle_is_refused() -> None:
    with pytest.raises(ConfigError, match="--model: applies to --perception detector only"):
        run_options(_args("--perception", "oracle", "--model", str(CANDIDATE)))


def test_bad_model_files_name_the_flag(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"--model .*missing\.onnx: no such file"):
        run_options(_args("--model", str(tmp_path / "missing.onnx")))
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a protobuf at all")
    with pytest.raises(ConfigError, match=r"--model .*junk\.onnx: not a loadable ONNX model"):
        run_options(_args("--model", str(junk)))
    graph = helper.make_graph([helper.make_node("Identity", ["x"], ["y"])], "g",
                              [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1])])
    foreign = tmp_path / "foreign.onnx"
    onnx.save(helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)]), str(foreign))
    with pytest.raises(ConfigError, match=r"--model .*foreign\.onnx: not a pipeinspect detector"):
        run_options(_args("--model", str(foreign)))


def test_bad_model_in_run_is_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["run", "default", "--model", str(tmp_path / "nope.onnx"), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: --model") and "no such file" in err[0]
    assert not out.exists()  # refused before a folder was made


def _short_run(tmp_path: Path, model: Path | None) -> dict:
    opts = RunOptions(seed=0, out=tmp_path / ("default" if model is None else model.stem), perception="detector",
                      images=False, progress=False, plots=False, report=False, max_time=120.0, detector_model=model)
    return run_mission(load_scenario(resources.find("scenarios", "default")), opts)


def test_a_run_names_the_model_it_flew(tmp_path: Path) -> None:
    chosen = _short_run(tmp_path, CANDIDATE)["detector_model"]
    assert chosen == {"file": str(CANDIDATE.resolve()), "sha256_16": _digest(CANDIDATE)}
    default = _short_run(tmp_path, None)["detector_model"]
    assert default["sha256_16"] == _digest(default_model_path()) != chosen["sha256_16"]
    on_disk = json.loads((tmp_path / CANDIDATE.stem / "metrics.json").read_text())
    assert on_disk["detector_model"] == chosen


def test_evaluate_passes_the_model_to_every_run(tmp_path: Path) -> None:
    tiny = {
        "name": "tiny", "origin": {"lat": 41.185, "lon": -8.7062}, "seabed": {"kind": "constant", "depth": 20.0},
        "pipelines": [{"name": "stub", "points": [[80.0, 60.0], [230.0, 110.0]]}],
        "survey_area": {"north": 0.0, "east": 0.0, "length": 300.0, "width": 250.0},
    }
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(yaml.safe_dump(tiny))
    out = tmp_path / "eval"
    base = ["evaluate", str(scenario), "--perception", "detector", "--no-baseline", "--workers", "1",
            "--max-time", "60", "--quiet", "--out", str(out)]
    assert main([*base, "--model", str(CANDIDATE)]) == 0
    metrics = json.loads(next((out / "runs").rglob("metrics.json")).read_text())
    assert metrics["detector_model"]["sha256_16"] == _digest(CANDIDATE)
    assert json.loads((out / "summary.json").read_text())["detector_model"] == str(CANDIDATE.resolve())
    assert json.loads((out / "evaluation.json").read_text())["detector_model"]["sha256_16"] == _digest(CANDIDATE)
    # The same folder with the default model is another evaluation, not a resume.
    assert main(base) == 2


def test_campaign_passes_the_model_to_every_run(tmp_path: Path) -> None:
    from pipeinspect.campaign.runner import CampaignOptions, run_campaign

    root = Path(resources.find("scenarios", "default")).parent.parent
    spec = yaml.safe_load((root / "campaigns" / "smoke.yaml").read_text())
    spec.update(base=str(root / "scenarios" / "default.yaml"), perception="oracle", max_time=120.0, runs=1)
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "campaign"
    with pytest.raises(ConfigError, match="--model: applies to detector perception only"):
        run_campaign(CampaignOptions(path, out, workers=1, progress=False, detector_model=CANDIDATE))
    run_campaign(CampaignOptions(path, out, workers=1, progress=False, perception="detector", detector_model=CANDIDATE))
    metrics = json.loads(next((out / "runs").rglob("metrics.json")).read_text())
    assert metrics["detector_model"]["sha256_16"] == _digest(CANDIDATE)
    assert json.loads((out / "campaign.json").read_text())["detector_model"]["sha256_16"] == _digest(CANDIDATE)
    with pytest.raises(ConfigError, match="holds another campaign"):  # the default model: another campaign
        run_campaign(CampaignOptions(path, out, workers=1, progress=False, perception="detector"))


@pytest.mark.parametrize("command", [["detector", "eval", "--tiles", "2"], ["detector", "run", "in.xtf", "--out", "o"]])
def test_detector_commands_refuse_a_bad_model_in_one_line(command: list[str], tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    junk = tmp_path / "junk.onnx"
    junk.write_bytes(b"not a protobuf at all")
    for model, why in ((tmp_path / "missing.onnx", "no such file"), (junk, "not a loadable ONNX model")):
        assert main([*command, "--model", str(model)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert err[-1].startswith(f"error: --model {model}") and why in err[-1], err
        assert not any("internal error" in line or "Traceback" in line for line in err), err
