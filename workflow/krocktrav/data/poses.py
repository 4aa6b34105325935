"""MCAP -> Parquet: one row per logged pose, typed columns (docs/formats.md).

Built on pyarrow, without pandas: this runs once per simulation job (62 in the default
study), and pandas' import was half of each job's start-up. `read_mcap` still gives a
DataFrame to callers that want one.
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING

import numpy as np
import pyarrow as pa

from krocktrav.errors import DataError, MissingFileError
from krocktrav.files import write_parquet
from krocktrav.sim.topics import END_REASONS, JOINT_TOPIC, POSE_TOPIC

if TYPE_CHECKING:
    import pandas as pd


class LogError(DataError):
    """An MCAP cannot be read; the message names the file. A KrockError: the CLI prints it
    as one line, without a traceback."""


def _decoders() -> list:
    from mcap.decoder import DecoderFactory
    from mcap_protobuf.decoder import DecoderFactory as ProtobufDecoderFactory

    class JsonDecoderFactory(DecoderFactory):
        def decoder_for(self, message_encoding, schema):
            return json.loads if message_encoding == "json" else None

    return [ProtobufDecoderFactory(), JsonDecoderFactory()]


def _euler(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll, pitch, yaw (ZYX, as pybullet's getEulerFromQuaternion) of (n, 4) xyzw quaternions."""
    x, y, z, w = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def read_mcap(path: str | os.PathLike) -> tuple[pd.DataFrame, dict]:
    """Poses and joints of one simulation MCAP as a DataFrame, plus its metadata records."""
    table, meta = read_mcap_table(path)
    return table.to_pandas(), meta


def read_mcap_table(path: str | os.PathLike) -> tuple[pa.Table, dict]:
    """Poses and joints of one simulation MCAP as an Arrow table, plus its metadata."""
    from mcap.reader import make_reader

    try:
        with open(path, "rb") as f:
            reader = make_reader(f, decoder_factories=_decoders())
            meta = {m.name: json.loads(m.metadata["json"]) for m in reader.iter_metadata()}
            f.seek(0)
            reader = make_reader(f, decoder_factories=_decoders())
            poses, joints = [], []
            for _, channel, message, decoded in reader.iter_decoded_messages(
                topics=[POSE_TOPIC, JOINT_TOPIC], log_time_order=False
            ):
                if channel.topic == POSE_TOPIC:
                    p, o = decoded.pose.position, decoded.pose.orientation
                    poses.append((message.log_time, p.x, p.y, p.z, o.x, o.y, o.z, o.w))
                else:
                    joints.append((message.log_time, decoded))
    except FileNotFoundError as e:
        raise MissingFileError(f"{path}: file does not exist") from e
    except Exception as e:  # the mcap reader raises many types on corrupt data
        raise LogError(f"{path}: not a readable MCAP file ({type(e).__name__}: {e})") from e
    for key in ("job", "robot", "episodes"):
        if key not in meta:
            raise LogError(f"{path}: MCAP has no '{key}' metadata record (truncated or foreign?)")
    return _to_table(path, poses, joints, meta), meta


def _dictionary(codes: np.ndarray, categories: list[str]) -> pa.DictionaryArray:
    """A string column with fixed categories, as pandas writes a Categorical (int8 codes,
    large_string values), so that the Parquet bytes match what readers always got."""
    return pa.DictionaryArray.from_arrays(
        pa.array(codes.astype(np.int8)), pa.array(categories, pa.large_string())
    )


def _to_table(path, poses, joints, meta) -> pa.Table:
    if not poses:
        raise LogError(f"{path}: MCAP holds no {POSE_TOPIC} messages")
    p = np.array(poses, dtype=np.float64)
    log_ns = np.array([r[0] for r in poses], dtype=np.int64)
    episodes = meta["episodes"]
    starts = np.array([e["start_ns"] for e in episodes], dtype=np.int64)
    ep = np.searchsorted(starts, log_ns, side="right") - 1
    if (ep < 0).any():
        raise LogError(f"{path}: poses before the first episode start")
    roll, pitch, yaw = _euler(p[:, 4:8])
    reasons = [e.get("end_reason", "time") for e in episodes]
    unknown = sorted(set(reasons) - set(END_REASONS))
    if unknown:
        raise LogError(f"{path}: episodes end for unknown reasons {unknown}; known {END_REASONS}")
    code = {r: i for i, r in enumerate(END_REASONS)}
    reason_codes = np.array([code[r] for r in reasons], np.int8)[ep]
    cols = {
        "map": _dictionary(np.zeros(len(p), np.int8), [meta["job"]["map"]]),
        "seed": pa.array(np.full(len(p), meta["job"]["seed"], np.int32)),
        "episode": pa.array(ep.astype(np.int32)),
        "t": pa.array((log_ns - starts[ep]) / 1e9),
        **{k: pa.array(p[:, i]) for i, k in enumerate(("x", "y", "z", "qx", "qy", "qz", "qw"), 1)},
        "roll": pa.array(roll),
        "pitch": pa.array(pitch),
        "yaw": pa.array(yaw),
        # Why the pose's episode ended, and when: cleaning labels the windows that reach
        # a flip (docs/formats.md).
        "end_reason": _dictionary(reason_codes, list(END_REASONS)),
        "end_s": pa.array(np.array([e["end_s"] for e in episodes], np.float64)[ep]),
    }
    names = meta["robot"].get("joint_names") or []
    if joints:
        if len(joints) != len(poses):
            raise LogError(f"{path}: {len(poses)} poses but {len(joints)} joint messages")
        jp = np.array([j["position"] for _, j in joints], dtype=np.float32)
        jv = np.array([j["velocity"] for _, j in joints], dtype=np.float32)
        for i, name in enumerate(names):
            cols[f"q_{name}"] = pa.array(jp[:, i])
            cols[f"dq_{name}"] = pa.array(jv[:, i])
    return pa.table(cols)


def mcap_to_parquet(mcap_path: str, out_parquet: str) -> pa.Table:
    """Write one simulation MCAP's poses as Parquet; return the table written."""
    table, _ = read_mcap_table(mcap_path)
    write_parquet(out_parquet, table)
    return table
