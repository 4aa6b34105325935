"""The MCAP topics of a simulation log (docs/formats.md): the seam between sim and data."""

POSE_TOPIC = "/krock/pose"
JOINT_TOPIC = "/krock/joints"
JOINT_SCHEMA = {
    "title": "krocktrav.JointState",
    "type": "object",
    "properties": {
        "episode": {"type": "integer"},
        "t": {"type": "number", "description": "simulated seconds since the episode start"},
        "name": {"type": "array", "items": {"type": "string"}},
        "position": {"type": "array", "items": {"type": "number"}},
        "velocity": {"type": "array", "items": {"type": "number"}},
    },
}
# Why an episode ended (`episodes` metadata record, `end_reason`): its time ran out, the
# robot came within the edge margin, or it tipped over (a failure: docs/patches.md).
CAMPAIGN_END_REASONS = ("time", "edge", "flipped")
# A navigation walk's outcome (nav.walk, docs/planning.md) is its episode's end reason.
WALK_END_REASONS = ("reached", "stuck", "left_map", "timeout", "gave_up")
END_REASONS = CAMPAIGN_END_REASONS + WALK_END_REASONS
