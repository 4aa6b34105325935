"""The navigation methods (`plan.methods`): the maps each plans on and whether it
replans as it walks (nav.navigate describes them)."""

from __future__ import annotations

from krocktrav.errors import DataError

# method: (the maps it plans on, closed loop)
METHODS = {
    "network": ("network", True),
    "network_open": ("network", False),
    "terrain": ("terrain", True),
    "terrain_open": ("terrain", False),
    "truth": ("truth", True),
    "straight": (None, False),
}
TUNED = ("network", "terrain", "truth")  # the map kinds nav.tune chooses parameters for


def maps_kind(method: str) -> str | None:
    if method not in METHODS:
        raise DataError(f"unknown planning method '{method}' (known: {', '.join(METHODS)})")
    return METHODS[method][0]


# The plan keys a walk reads (nav.walk; the rules pass exactly these).
TRIAL_KEYS = (
    "tolerance_m",
    "time_limit_s",
    "stuck_s",
    "stuck_m",
    "lookahead_m",
    "replan_s",
    "switch_margin",
)
