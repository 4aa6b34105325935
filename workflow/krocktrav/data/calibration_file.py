"""Reading the flat-ground calibration (`krocktrav calibrate`'s JSON) back.

Kept apart from `krocktrav.data.calibration`, which measures it and imports the
advancement code: the advancement, patch and probe stages read a calibration without
importing what makes one (no import cycle). See docs/patches.md.
"""

from __future__ import annotations

from krocktrav.errors import DataError
from krocktrav.files import read_json


def load_calibration(path: str) -> dict:
    cal = read_json(path)
    for key in (
        "window_s",
        "mean_advancement_m",
        "max_advancement_m",
        "steady_start_s",
        "heading_window_s",
        "footprint",
    ):
        if key not in cal:
            raise DataError(f"{path}: calibration has no '{key}' (rerun `krocktrav calibrate`)")
    return cal
