"""A Foxglove layout for a run's topics, so that a bag or the live server opens ready to read.

The layout is written in the file format Foxglove's "Import layout" reads (and Lichtblick's):
``configById`` (each panel's settings under ``Type!id``) and ``layout`` (a tree of splits
and tabs naming those panels). Panels and message paths:

- contact forces (N), one line a wheel: ``<wheel>/contact_force.wrench.force.z`` (one
  truck); a train's wheels come and go, so its truth is the per-wheel passage summary
  (``wayside/truth/wheels``, a Diagnostics panel);
- the crib circuits' shear-difference loads per rail: ``wayside/cribs.effort[i]``;
- rail accelerations: ``<sensor>/imu/data_raw.linear_acceleration.z``;
- sleeper displacements: ``wayside/sleepers.position[i]``;
- the detector's verdicts (``wayside/impacts``), the wheels' defects, the site, the
  simulator's status: Diagnostics and Raw Messages panels.

Every series is stamped by its message header (``headerStamp``: simulated time). This module
knows topics and message fields only (no simulation, no Foxglove package).
"""

from __future__ import annotations

import json
from typing import Sequence

from .topics import (CRIBS, IMPACTS, SITE, SLEEPERS, STATUS, TRUTH_DEFECTS, TRUTH_WHEELS,
                     WHEELS, resolve)

__all__ = ["wayside_layout", "layout_paths", "layout_json"]


class _Ids:
    def __init__(self):
        self.config: dict = {}

    def add(self, kind: str, config: dict) -> str:
        pid = f"{kind}!rd{len(self.config):02d}"
        self.config[pid] = config
        return pid


def _split(direction: str, first, second, percent: float = 50.0) -> dict:
    return {"direction": direction, "first": first, "second": second,
            "splitPercentage": percent}


def _stack(direction: str, items: list):
    """Panels side by side (row) or stacked (column), equal shares."""
    if len(items) == 1:
        return items[0]
    return _split(direction, items[0], _stack(direction, items[1:]), 100.0 / len(items))


def _plot(ids: _Ids, title: str, series: list[tuple[str, str]]) -> str:
    return ids.add("Plot", {
        "title": title,
        "paths": [{"value": path, "label": label, "enabled": True,
                   "timestampMethod": "headerStamp"} for path, label in series],
        "showLegend": True, "legendDisplay": "top", "showXAxisLabels": True,
        "showYAxisLabels": True, "isSynced": True, "xAxisVal": "timestamp",
        "followingViewWidth": 0.05})


def wayside_layout(namespace: str, cribs: Sequence[str], sleepers: Sequence[str],
                   rails: Sequence[str], train: bool) -> dict:
    """The layout for a run in ``namespace`` with these sensors: the names and order of the
    cribs' and sleepers' JointState channels, and the rail accelerometers' names."""
    ids = _Ids()

    def t(rel: str) -> str:
        return resolve(namespace, rel)
    if train:
        forces = ids.add("DiagnosticSummary", {"topicToRender": t(TRUTH_WHEELS),
                                               "minLevel": 0, "sortByLevel": True})
    else:
        forces = _plot(ids, "Contact forces, simulated (N)",
                       [(f"{t(f'wheels/{w}/contact_force')}.wrench.force.z", w)
                        for w in WHEELS])
    per_rail = []
    for rail in ("left", "right"):
        mine = [(i, c) for i, c in enumerate(cribs) if c.endswith(f"_{rail}")]
        if mine:
            per_rail.append(_plot(ids, f"Crib circuits, {rail} rail (N)",
                                  [(f"{t(CRIBS)}.effort[{i}]", c) for i, c in mine]))
    accels = [(f"{t(f'wayside/{c}/imu/data_raw')}.linear_acceleration.z", c)
              for c in list(rails) + [c for c in cribs if c.endswith("_left")][:3]]
    signals = []
    if accels:
        signals.append(_plot(ids, "Rail accelerations (m/s^2)", accels))
    if sleepers:
        signals.append(_plot(ids, "Sleeper displacements (m)",
                             [(f"{t(SLEEPERS)}.position[{i}]", s)
                              for i, s in enumerate(sleepers)]))
    plots = _stack("column", [forces] + ([_stack("row", per_rail)] if per_rail else [])
                   + ([_stack("row", signals)] if signals else []))
    verdicts = ids.add("DiagnosticSummary", {"topicToRender": t(IMPACTS), "minLevel": 0,
                                             "sortByLevel": False})
    detail = ids.add("DiagnosticStatusPanel", {"topicToRender": t(IMPACTS)})
    truth = ids.add("RawMessages", {"topicPath": t(TRUTH_DEFECTS), "expansion": "all"})
    site = ids.add("RawMessages", {"topicPath": t(SITE), "expansion": "none"})
    status = ids.add("DiagnosticSummary", {"topicToRender": t(STATUS), "minLevel": 0})
    side = ids.add("Tab", {"activeTabIdx": 0, "tabs": [
        {"title": "verdicts", "layout": _split("column", verdicts, detail, 60.0)},
        {"title": "defects", "layout": truth},
        {"title": "site", "layout": site},
        {"title": "run", "layout": status}]})
    return {"configById": ids.config, "globalVariables": {}, "userNodes": {},
            "playbackConfig": {"speed": 1.0}, "layout": _split("row", plots, side, 70.0)}


def layout_json(layout: dict) -> str:
    return json.dumps(layout, indent=2, sort_keys=True) + "\n"


def layout_paths(layout: dict) -> list[tuple[str, str]]:
    """Every (panel id, message path or topic) the layout reads."""
    out = []
    for pid, cfg in layout["configById"].items():
        for p in cfg.get("paths", []):
            out.append((pid, p["value"]))
        for key in ("topicToRender", "topicPath"):
            if key in cfg:
                out.append((pid, cfg[key]))
    return out
