"""Shared helpers of the benchmark scripts (run them as ``python benchmarks/<name>.py``)."""

from __future__ import annotations

import numpy as np


def sites(count: int) -> list[dict]:
    """``count`` ground sites spread in longitude over three latitude bands (scenario YAML form)."""
    lon = np.linspace(-180.0, 180.0, count, endpoint=False)
    lat = np.tile([0.0, 40.0, -40.0], count)[:count]
    return [
        {"name": f"s{i}", "lat_deg": float(lat[i]), "lon_deg": float(lon[i]), "alt_km": 0.0}
        for i in range(count)
    ]
