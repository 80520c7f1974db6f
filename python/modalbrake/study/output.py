"""The study's files: results.json, report.md (:mod:`.report`) and the figures (:mod:`.figures`)."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .config import is_realtime
from .run import StudyResult


def results_json(result: StudyResult) -> dict:
    """The JSON document: parameters, settings, methods and one record per method and setting."""
    return dict(
        study="Hamad et al., Sec. 4: closed-loop braking of the Panda (joints 1, 2, 4), six settings",
        robot=dict(name="panda", moving_joints=[1, 2, 4], locked="ready pose (docs/limits.md#panda)"),
        config=asdict(result.config),
        motions=[m.as_dict() for m in result.motions],
        settings=[asdict(s) for s in result.settings],
        methods=[dict(name=m, realtime=is_realtime(m)) for m in result.methods],
        wall_time=result.wall_time, machine=result.machine, notes=result.notes,
        records=[_jsonable(r) for r in result.records],
    )


def _jsonable(value):
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (np.floating, float)):
        return None if not np.isfinite(value) else float(value)
    if isinstance(value, (np.integer,)):
        return int(value)
    if isinstance(value, np.bool_):
        return bool(value)
    return value


def write_study(result: StudyResult, out, figures: bool = True) -> dict:
    """Writes DIR/results.json, DIR/report.md and the figures; returns {name: path}."""
    from .report import render_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    if figures:
        from .figures import draw_figures

        paths.update(draw_figures(result, out))
    paths["results.json"] = out / "results.json"
    paths["results.json"].write_text(json.dumps(results_json(result), indent=1))
    paths["report.md"] = out / "report.md"
    paths["report.md"].write_text(render_report(result, {k: Path(v).name for k, v in paths.items()}))
    return paths
