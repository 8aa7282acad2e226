"""The campaign report links a run's number to its report.html only where that report was kept."""

from __future__ import annotations

from pathlib import Path

from pipeinspect.campaign.report_html import _runs_table


def test_links_only_to_reports_that_exist(tmp_path: Path) -> None:
    out = tmp_path / "campaign"
    kept, dropped = out / "runs" / "0", out / "runs" / "1"
    for d in (kept, dropped):
        d.mkdir(parents=True)
    (kept / "report.html").write_text("<html></html>")  # a failed run: kept; the success's report was dropped
    rows = [{"index": 0, "run_dir": str(kept), "status": "error"}, {"index": 1, "run_dir": str(dropped), "status": "ok"},
            {"index": 2, "run_dir": None, "status": "error"}]
    html = _runs_table(out, rows, lambda r: "")
    assert html.count("<a href=") == 1 and '<a href="runs/0/report.html">0</a>' in html
    assert html.count('title="report not kept"') == 2
