"""Numbers read off a study table: stability borders, zone probabilities, worst zones."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from amb_bench.sweep.plots import STABILITY_COLUMN, ZONE_COLUMNS, ZONES, border_map
from amb_bench.sweep.study import Study


def border_positions(data: dict, x: str, y: str, controller: str) -> list[float]:
    """Values of ``x`` where the largest real part, maximized over ``y``, changes sign
    (linear interpolation between grid neighbours): the stability border along x."""
    xs, _, grid = border_map(data, x, y, controller)
    worst = np.fmax.reduce(grid, axis=0)  # NaN only where every row is invalid
    found = []
    for x0, x1, v0, v1 in zip(xs[:-1], xs[1:], worst[:-1], worst[1:], strict=True):
        if np.isfinite(v0) and np.isfinite(v1) and (v0 < 0) != (v1 < 0):
            found.append(float(x0 + (x1 - x0) * v0 / (v0 - v1)))
    return found


def summarize(study: Study, table: pa.Table) -> dict:
    """Per controller: rows, errors; the stability border along the first grid parameter
    (over the second); the probability of zone A and the worst zone of each zone column."""
    data = table.to_pydict()
    grids = [p.name for p in study.parameters if p.kind == "grid"]
    result: dict = {"rows": table.num_rows, "controllers": {}}
    for controller in (c.name for c in study.controllers):
        mine = [i for i, n in enumerate(data["controller"]) if n == controller]
        entry: dict = {"rows": len(mine),
                       "errors": sum(data["error"][i] is not None for i in mine)}
        if STABILITY_COLUMN in data and len(grids) >= 2:
            entry["stability_border"] = {grids[0]: border_positions(data, grids[0], grids[1],
                                                                    controller)}
        for column in (c for c in ZONE_COLUMNS if c in data):
            zones = [data[column][i] for i in mine if data[column][i] is not None]
            entry[column] = {
                "probability_A": zones.count("A") / len(zones) if zones else None,
                "worst": max(zones, key=ZONES.index) if zones else None}
        result["controllers"][controller] = entry
    return result
