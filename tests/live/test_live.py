"""The live view as Foxglove sees it: a Foxglove-protocol WebSocket client subscribes to every
channel of a short run and decodes messages of the advertised schema; the MCAP the run records
holds the same channels and schemas."""

from __future__ import annotations

import asyncio
import socket
import threading
from pathlib import Path

import pytest

from pipeinspect.cli import main
from pipeinspect.config import load_scenario
from pipeinspect.live import live_observers
from pipeinspect.live.server import JSON_SCHEMAS, SONAR_TOPICS, TOPICS
from pipeinspect.mission.run import MissionRun, RunOptions
from pipeinspect.observer import RunObserver
from tests.live.wsclient import capture

HERE = Path(__file__).resolve().parent
SHORT = HERE / "short.yaml"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Gate(RunObserver):
    """Holds the run at its start until the test's client has subscribed (so nothing is missed)."""

    def __init__(self) -> None:
        self.subscribed = threading.Event()

    def on_start(self, run: MissionRun) -> None:
        assert self.subscribed.wait(30), "the client did not subscribe"


def _live_run(tmp_path: Path, perception: str, max_time: float | None) -> tuple[MissionRun, dict, object]:
    port = _free_port()
    gate = Gate()
    opts = RunOptions(seed=1, out=tmp_path / "run", perception=perception, images=True, progress=False,
                      plots=False, report=False, live=True, live_port=port, max_time=max_time)
    run = MissionRun(load_scenario(SHORT), opts, observers=[*live_observers(opts), gate])
    want = set(TOPICS) - (SONAR_TOPICS if perception == "oracle" else set())
    result: dict = {}
    thread = threading.Thread(target=lambda: result.update(run.run()))
    thread.start()
    try:
        cap = asyncio.run(capture(f"ws://127.0.0.1:{port}", 120.0, subscribed=gate.subscribed, want=want))
    finally:
        gate.subscribed.set()
        thread.join(120)
    return run, result, cap


def _check_schemas(cap: object, topics: set[str], silent: frozenset[str] = frozenset()) -> None:
    """Every topic advertised, each message decoded with its schema; ``silent`` ones may have none."""
    advertised = {ch["topic"]: ch for ch in cap.channels.values()}  # type: ignore[attr-defined]
    assert set(advertised) == topics
    for topic in topics:
        ch = advertised[topic]
        msgs = cap.messages.get(topic, [])  # type: ignore[attr-defined]
        assert msgs or topic in silent, f"no message on {topic}"
        assert ch["schemaName"] == TOPICS[topic], topic
        if topic in JSON_SCHEMAS:
            required = JSON_SCHEMAS[topic]["required"]
            assert all(set(required) <= set(m) for m in msgs), topic
        else:  # decoded with the advertised protobuf schema: its full name is the schema's
            assert all(m.DESCRIPTOR.full_name == TOPICS[topic] for m in msgs), topic


def test_client_receives_every_channel_of_a_whole_short_mission(tmp_path):
    """Oracle perception (no sonar channels), camera on: search, track, inspect, end, all streamed."""
    run, m, cap = _live_run(tmp_path, "oracle", None)
    assert m["outcome"] == "completed"
    topics = set(TOPICS) - SONAR_TOPICS
    _check_schemas(cap, topics)
    fix = cap.messages["/vehicle/fix"][-1]
    assert abs(fix.latitude - 41.185) < 0.01 and abs(fix.longitude + 8.7062) < 0.01
    status = cap.messages["/tree/status"][0]
    assert status["active_branch"][0] in {"detect_pipeline", "failsafe_trigger", "track_pipeline"}
    assert {m["phase"] for m in cap.messages["/tree/status"]} >= {"search"}
    entities = {e.id for m in cap.messages["/scene/static"] for e in m.entities}
    assert {"seabed", "areas"} <= entities
    jpeg = cap.messages["/camera/image"][0]
    assert jpeg.format == "jpeg" and jpeg.data[:2] == b"\xff\xd8"


def test_client_receives_the_waterfall_with_detector_boxes(tmp_path):
    """Sonar + ONNX detector for the first simulated minutes: the waterfall image and its boxes."""
    run, m, cap = _live_run(tmp_path, "detector", 150.0)
    # the run stops before the inspection: every channel but the camera carries data
    _check_schemas(cap, set(TOPICS), silent=frozenset({"/camera/image"}))
    wf = cap.messages["/sss/waterfall"][-1]
    assert wf.encoding == "mono8" and wf.width * wf.height == len(wf.data) > 0
    boxes = [p for a in cap.messages["/sss/detections"] for p in a.points]
    assert m["detections"] > 0 and boxes, "the detector's boxes were not streamed"
    assert all(len(b.points) == 4 for b in boxes)


def test_recorded_mcap_has_the_live_channels(tmp_path):
    from mcap.reader import make_reader

    opts = RunOptions(seed=1, out=tmp_path / "run", perception="oracle", images=False, progress=False,
                      plots=False, report=False, record=frozenset({"rosbag"}), max_time=120.0)
    MissionRun(load_scenario(SHORT), opts, observers=live_observers(opts)).run()
    with (tmp_path / "run" / "foxglove.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    got = {ch.topic: summary.schemas[ch.schema_id].name for ch in summary.channels.values()}
    # a channel enters the MCAP with its first message: the camera is off before the inspection
    assert got == {t: s for t, s in TOPICS.items() if t not in SONAR_TOPICS | {"/camera/image"}}
    counts = summary.statistics.channel_message_counts
    by_topic = {ch.topic: counts.get(cid, 0) for cid, ch in summary.channels.items()}
    assert 110 <= by_topic["/vehicle/fix"] <= 130 and 220 <= by_topic["/tf"] <= 260  # 1 Hz and 2 Hz of sim time, 120 s
    assert by_topic["/tree/status"] >= 24 and by_topic["/blackboard"] >= 22


def test_port_in_use_is_a_clear_error(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        rc = main(["run", str(SHORT), "--out", str(tmp_path / "r"), "--perception", "oracle", "--no-images",
                   "--quiet", "--max-time", "10", "--live", "--live-port", str(port)])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --live-port") and "Traceback" not in err


def test_bad_port_is_refused(capsys):
    with pytest.raises(SystemExit) as e:
        main(["run", str(SHORT), "--live-port", "99999"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--live-port" in err and "1..65535" in err and "Traceback" not in err
