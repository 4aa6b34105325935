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
# Map kinds that are the same at every heading (nav.terrain_cost): a heading tolerance
# changes none of their plans.
HEADING_FREE = ("terrain",)


def maps_kind(method: str) -> str | None:
    if method not in METHODS:
        raise DataError(f"unknown planning method '{method}' (known: {', '.join(METHODS)})")
    return METHODS[method][0]


def tune_variants(plan: dict, kind: str | None) -> list[dict]:
    """The cost variants of the tuning sweep (`plan.tune`): every `failure_m` with every
    `heading_tolerance_deg`, in that order; for a kind whose maps do not depend on the
    heading, the first tolerance only (the others would walk the same plans again)."""
    t = plan["tune"]
    tols = t["heading_tolerance_deg"][:1] if kind in HEADING_FREE else t["heading_tolerance_deg"]
    return [
        {"failure_m": float(f), "heading_tolerance_deg": float(h)}
        for f in t["failure_m"]
        for h in tols
    ]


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
