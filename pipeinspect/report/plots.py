"""PNG plots of a mission run, next to its metrics.

The plots read a finished run through :class:`RunView` (the mission's ``MissionRun`` is one):
the report sits below the mission and never imports it.
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Protocol

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Polygon as PolygonPatch  # noqa: E402

from pipeinspect.config.scenario import Scenario  # noqa: E402
from pipeinspect.world.pipeline import PipelineModel  # noqa: E402
from pipeinspect.world.world import World  # noqa: E402

# The paper's Fig. 2 colours: Rows yellow, Goto green, Tracking blue.
MANEUVER_COLOURS = {"rows": "#e6b800", "goto": "#2ca02c", "follow_reference": "#1f4fd6", "station_keeping": "#7f7f7f",
                    "none": "#bbbbbb"}
INSPECTION_COLOUR = "#d62ad6"
# One colour per pipeline, apart from the maneuver colours above.
PIPE_COLOURS = ["#8c564b", "#ff7f0e", "#17becf", "#7f3c8d", "#bcbd22", "#e377c2", "#000080"]


class ImagedView(Protocol):
    """The camera's imaged bookkeeping: exposed along-pipe bins of ``bin_m`` metres per pipeline."""

    @property
    def bin_m(self) -> float: ...

    def exposed_bins(self, pipe: PipelineModel) -> np.ndarray: ...


class RunView(Protocol):
    """What the plots read of a finished run."""

    out: Path
    world: World
    scenario: Scenario
    perception: Any  # its ``excerpt`` (image, boxes, caption), if it has one, becomes waterfall.png
    root: Any  # the py_trees root, drawn as tree.png

    @property
    def imaged(self) -> ImagedView: ...

    @property
    def metrics(self) -> dict[str, Any]: ...  # metrics.json's content (imaged_fraction, pipes …)

    @property
    def opt(self) -> Any: ...  # ``seed``

    @property
    def path(self) -> Sequence[Any]: ...  # samples with north, east, est_north, est_east, kind, phase

    @property
    def lost_events(self) -> Sequence[tuple[float, float, float]]: ...  # (t, north, east)

    def tracker(self) -> Any: ...  # None, or has ``positions`` with north, east, fresh


def write_run_plots(run: RunView) -> list[Path]:
    out = [mission_map(run, run.out / "mission_map.png")]
    wf = getattr(run.perception, "excerpt", None)
    if wf is not None:
        out.append(waterfall_excerpt(wf, run.out / "waterfall.png"))
    tree = tree_diagram(run.root, run.out)
    if tree is not None:
        out.append(tree)
    return out


def mission_map(run: RunView, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(9, 9))
    for zone in run.world.zones.specs:
        poly = np.array(zone.polygon)
        ax.add_patch(PolygonPatch(poly[:, ::-1], closed=True, facecolor="#ff000022", edgecolor="red", lw=1.2,
                                  label=f"restricted zone {zone.name}"))
    _pipes(ax, run)
    area = run.scenario.survey_area
    b = np.radians(area.bearing)
    d, r = np.array([np.cos(b), np.sin(b)]), np.array([-np.sin(b), np.cos(b)])
    c0 = np.array([area.north, area.east])
    corners = np.array([c0, c0 + area.length * d, c0 + area.length * d + area.width * r, c0 + area.width * r, c0])
    ax.plot(corners[:, 1], corners[:, 0], color="#e6b800", lw=0.8, ls=":", label="survey area")
    path_rows = run.path
    if path_rows:
        n = np.array([p.north for p in path_rows])
        e = np.array([p.east for p in path_rows])
        kinds = [p.kind for p in path_rows]
        phases = [p.phase for p in path_rows]
        labels = [("inspection" if ph == "inspect" and k == "goto" else k) for k, ph in zip(kinds, phases, strict=True)]
        seen: set[str] = set()
        start = 0
        for k in range(1, len(n) + 1):
            if k < len(n) and labels[k] == labels[start]:
                continue
            label = labels[start]
            colour = INSPECTION_COLOUR if label == "inspection" else MANEUVER_COLOURS.get(label, "k")
            ax.plot(e[max(start - 1, 0):k], n[max(start - 1, 0):k], color=colour, lw=1.3, zorder=3,
                    label=None if label in seen else _label(label))
            seen.add(label)
            start = k
        ax.plot(e[0], n[0], "k^", ms=9, label="start")
        # The navigation estimate: where the vehicle believed it was (the mission's frame).
        ax.plot([p.est_east for p in path_rows], [p.est_north for p in path_rows], color="k", lw=0.7, ls=(0, (4, 3)),
                alpha=0.7, zorder=4, label="estimated track (navigation)")
    tr = run.tracker()
    if tr is not None and tr.positions:
        pos = np.array([tr.surveyed(p) for p in tr.positions if p.fresh])
        if len(pos):
            ax.plot(pos[:, 1], pos[:, 0], "s", color="#00b050", ms=2.5, alpha=0.5, zorder=1,
                    label="stored positions (GPS-corrected)")
    if run.lost_events:
        lost = np.array([(x[1], x[2]) for x in run.lost_events])
        ax.plot(lost[:, 1], lost[:, 0], "s", color="red", ms=8, label="AUV at last detection")
    _frame_on_mission(ax, run)
    m = run.metrics
    ax.set_title(f"{run.scenario.name} seed {run.opt.seed} — imaged {m.get('imaged_fraction', '?')}, "
                 f"track RMS {m.get('track_rms_m', '?')} m, {m.get('outcome', '')}", fontsize=10)
    ax.set_xlabel("east (m)")
    ax.set_ylabel("north (m)")
    ax.set_aspect("equal", adjustable="box")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _pipes(ax: Any, run: RunView) -> None:
    """Each pipeline in its own colour: exposed solid, buried dashed, the imaged parts thick."""
    per = {p["name"]: p for p in run.metrics.get("pipes", [])}
    for i, pipe in enumerate(run.world.pipelines):
        colour = PIPE_COLOURS[i % len(PIPE_COLOURS)]
        s = pipe.sample(run.imaged.bin_m)
        buried = s[:, 3] >= 1.0
        frac = per.get(pipe.name, {}).get("imaged_fraction")
        label = f"pipeline {pipe.name}" + (f" (imaged {frac:.2f})" if frac is not None else "")
        # The pipe line above the tracks (they run over it during inspection), its imaged band below.
        ax.plot(np.where(buried, np.nan, s[:, 1]), s[:, 0], color=colour, lw=1.3, alpha=0.95, label=label, zorder=5)
        ax.plot(np.where(buried, s[:, 1], np.nan), s[:, 0], color=colour, lw=1.3, ls="--", alpha=0.95,
                label=f"{pipe.name} buried" if buried.any() else None, zorder=5)
        idx = run.imaged.exposed_bins(pipe)
        if idx.size:
            mask = np.zeros(len(s), dtype=bool)
            mask[np.clip(idx, 0, len(s) - 1)] = True
            ax.plot(np.where(mask, s[:, 1], np.nan), s[:, 0], color=colour, lw=8, alpha=0.4, solid_capstyle="butt",
                    label=f"{pipe.name} imaged", zorder=1)


def _frame_on_mission(ax: Any, run: RunView) -> None:
    """Zoom on what the vehicle and the pipelines occupy; zones far away are clipped."""
    pts = [np.array([(p.north, p.east) for p in run.path])] if run.path else []
    pts += [p.points for p in run.world.pipelines]
    if not pts:
        return
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.08 * float(max(hi - lo)) + 20.0
    ax.set_xlim(lo[1] - pad, hi[1] + pad)
    ax.set_ylim(lo[0] - pad, hi[0] + pad)


def _label(kind: str) -> str:
    return {"rows": "Rows", "goto": "Goto", "follow_reference": "Tracking", "station_keeping": "StationKeeping",
            "inspection": "inspection (Goto, camera on)"}.get(kind, kind)


def waterfall_excerpt(excerpt: Any, path: Path) -> Path:
    """``excerpt``: image (rows = pings, cols = port reversed | starboard) and boxes in its pixels.

    Left the raw waterfall, right the same with the detector's boxes; overlapping boxes of
    successive detector runs are thinned to one per ~window so the pipe stays visible."""
    image, boxes, meta = excerpt
    vmax = float(np.percentile(image, 99.5)) or 1.0
    fig, axes = plt.subplots(1, 2, figsize=(13, 6), sharey=True)
    for ax in axes:
        ax.imshow(image, cmap="copper", aspect="auto", vmin=0.0, vmax=vmax)
        ax.set_xlabel("port  ← slant sample →  starboard")
    shown: list[tuple[float, float]] = []
    for x0, y0, x1, y1, score in sorted(boxes, key=lambda b: -b[4]):
        cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
        if any(abs(cx - sx) < 40 and abs(cy - sy) < 0.6 * (y1 - y0) for sx, sy in shown):
            continue
        shown.append((cx, cy))
        axes[1].add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, color="cyan", lw=1.2))
        axes[1].text(x0, y0 - 3, f"{score:.2f}", color="cyan", fontsize=7)
    axes[0].set_ylabel("ping")
    axes[0].set_title("side-scan waterfall")
    axes[1].set_title(f"detector boxes ({len(shown)} of {len(boxes)} shown)")
    fig.suptitle(f"waterfall excerpt, {meta}")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def tree_diagram(root: Any, out: Path) -> Path | None:
    """The tree as py_trees renders it (dot → PNG); None without Graphviz's ``dot``."""
    if shutil.which("dot") is None:
        return None
    import contextlib
    import io

    import py_trees

    with contextlib.redirect_stdout(io.StringIO()):  # render_dot_tree prints every file it writes
        py_trees.display.render_dot_tree(root, target_directory=str(out), name="tree", with_blackboard_variables=False)
    for extra in ("tree.svg",):
        (out / extra).unlink(missing_ok=True)
    return out / "tree.png"
