"""One MCAP of simulated runs: poses and joints on the topics of `sim.topics`, metadata
records as JSON. Shared by the simulation campaign (`sim.simulate`) and the plan trials
(`nav.walk`), so every run of the project is logged the same way (docs/formats.md).

Log times are simulated nanoseconds on the job's clock; nothing here reads a wall clock.
"""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

from krocktrav import __version__
from krocktrav.sim.topics import JOINT_SCHEMA, JOINT_TOPIC, POSE_TOPIC


def code_version() -> str:
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            capture_output=True,
            text=True,
            cwd=Path(__file__).parent,
            timeout=5,
        )
        return f"{__version__}+{out.stdout.strip()}" if out.returncode == 0 else __version__
    except (OSError, subprocess.SubprocessError):
        return __version__


class RunLog:
    """An open MCAP file (foxglove-sdk, zstd, one compression thread: same bytes every
    time). Write poses with `state`, metadata with `meta`, then `close`."""

    def __init__(self, path: str | Path):
        import foxglove
        from foxglove.channels import PoseInFrameChannel
        from foxglove.mcap import MCAPWriteOptions
        from foxglove.messages import Pose, PoseInFrame, Quaternion, Timestamp, Vector3

        self._msg = (Pose, PoseInFrame, Quaternion, Timestamp, Vector3)
        # Held for the log's lifetime: when the context goes, its channels close.
        self._ctx = ctx = foxglove.Context()
        self._writer = foxglove.open_mcap(
            str(path),
            allow_overwrite=True,
            context=ctx,
            writer_options=MCAPWriteOptions(compression_threads=0),
        )
        self._pose = PoseInFrameChannel(POSE_TOPIC, context=ctx)
        self._joints = foxglove.Channel(
            JOINT_TOPIC,
            schema=foxglove.Schema(
                name="krocktrav.JointState",
                encoding="jsonschema",
                data=json.dumps(JOINT_SCHEMA).encode(),
            ),
            message_encoding="json",
            context=ctx,
        )

    def state(self, krock, episode: int, t: float, t_ns: int) -> tuple[tuple, tuple, float]:
        """Log the robot's pose and joints at job time t_ns (episode time t); return
        `krock.pose_floats()` (position, orientation, tilt) for the caller's checks."""
        Pose, PoseInFrame, Quaternion, Timestamp, Vector3 = self._msg
        pos, quat, tilt = krock.pose_floats()
        self._pose.log(
            PoseInFrame(
                timestamp=Timestamp(sec=t_ns // 1_000_000_000, nsec=t_ns % 1_000_000_000),
                frame_id="world",
                pose=Pose(
                    position=Vector3(x=pos[0], y=pos[1], z=pos[2]),
                    orientation=Quaternion(x=quat[0], y=quat[1], z=quat[2], w=quat[3]),
                ),
            ),
            log_time=t_ns,
        )
        jp, jv = krock.joint_lists()
        # %-formatting: the values json.dumps(round(v, 6)) would give, 4x cheaper
        # (the fastest of the formatting options measured; hence the noqa).
        msg = '{"episode":%d,"t":%r,"position":[%s],"velocity":[%s]}' % (  # noqa: UP031
            episode,
            t,
            ",".join(["%.6f" % v for v in jp]),  # noqa: UP031
            ",".join(["%.5f" % v for v in jv]),  # noqa: UP031
        )
        self._joints.log(msg.encode(), log_time=t_ns)
        return pos, quat, tilt

    def meta(self, name: str, obj) -> None:
        self._writer.write_metadata(name, {"json": json.dumps(obj, sort_keys=True)})

    def close(self) -> None:
        self._writer.close()
