"""ROS 2 MCAP files of trajectories: written from plain dicts, read without message classes.

Layout of one file (docs/ros.md has the full table):

* profile "ros2", schemas "ros2msg" with every nested definition embedded, messages "cdr";
* the solution's topics (see traj_gen.io.messages), each message logged on the trajectory's
  own time line, so ``ros2 bag play`` replays the motion in real time;
* ``/traj_gen/trajectory_data`` (std_msgs/String): one JSON document with every array of the
  Trajectory (q, dq, ddq at every sample, tau, grf, contact flags, extras), the request, the
  stages, the problem size and the verification: :func:`read_trajectory` rebuilds the
  Trajectory from it exactly;
* a metadata record "traj_gen" (trajectory id, robot, task, duration, stamp).

A file is written to ``<name>.tmp`` and renamed when complete, so a crash never leaves a
partial file under the final name.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.writer import CompressionType
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer

from traj_gen.io.messages import DATA_TOPIC, Record, trajectory_from_json, trajectory_records
from traj_gen.io.schemas import msg_definition
from traj_gen.trajectory import Trajectory

METADATA_NAME = "traj_gen"


class McapReadError(ValueError):
    """A file is missing, not an MCAP file, or does not hold a traj_gen trajectory."""


@dataclass
class RawMessage:
    topic: str
    type_name: str
    log_time: int  # ns
    data: bytes  # CDR


def write_records(path: str | Path, records: Iterable[Record],
                  metadata: dict[str, str] | None = None) -> Path:
    """Write ``records`` to a ROS 2 MCAP file atomically (temporary name, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as stream:
            writer = Writer(stream, compression=CompressionType.ZSTD)
            schemas: dict[str, Any] = {}
            for seq, record in enumerate(records):
                schema = schemas.get(record.type_name)
                if schema is None:
                    schema = writer.register_msgdef(record.type_name,
                                                    msg_definition(record.type_name))
                    schemas[record.type_name] = schema
                writer.write_message(record.topic, schema, record.message,
                                     log_time=record.log_time, publish_time=record.log_time,
                                     sequence=seq)
            if metadata:
                writer.add_metadata(METADATA_NAME, {k: str(v) for k, v in metadata.items()})
            writer.finish()
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_trajectory(path: str | Path, traj: Trajectory, stamp_ns: int,
                     namespace: str = "/planner", trajectory_id: str = "",
                     wall_time: float | None = None,
                     records: list[Record] | None = None) -> Path:
    """Record a solution (all its topics) to ``path``. ``records`` skips rebuilding them."""
    if records is None:
        records = trajectory_records(traj, stamp_ns, namespace, trajectory_id, wall_time)
    metadata = {"trajectory_id": trajectory_id, "robot": traj.robot, "task": traj.task,
                "duration": repr(traj.duration), "stamp_ns": str(int(stamp_ns)),
                "namespace": namespace, "nodes": str(traj.n_nodes)}
    return write_records(path, records, metadata)


def _open_reader(stream: Any, path: Path, decoders: bool = False) -> Any:
    try:
        factories = [DecoderFactory()] if decoders else []
        return make_reader(stream, decoder_factories=factories)
    except Exception as exc:  # bad magic, truncated header, ...
        raise McapReadError(f"{path}: not a readable MCAP file ({exc})") from None


def _check(path: Path) -> None:
    if not path.is_file():
        raise McapReadError(f"{path}: no such MCAP file")


def iter_raw(path: str | Path) -> Iterator[RawMessage]:
    """Every message of a file in log-time order, as CDR bytes with its schema name."""
    path = Path(path)
    _check(path)
    with open(path, "rb") as stream:
        reader = _open_reader(stream, path)
        try:
            for schema, channel, message in reader.iter_messages(log_time_order=True):
                yield RawMessage(channel.topic, schema.name if schema else "", message.log_time,
                                 message.data)
        except Exception as exc:  # a corrupt file raises many kinds (struct, zstd, OS)
            raise McapReadError(f"{path}: corrupt MCAP file ({exc})") from None


def plain(value: Any) -> Any:
    """A decoded message (mcap_ros2 dynamic object) as nested dicts and lists."""
    slots = getattr(type(value), "__slots__", None)
    if slots and not isinstance(value, (str, bytes)):
        return {name: plain(getattr(value, name)) for name in slots}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, bytes | bytearray):
        return list(value)
    if hasattr(value, "tolist"):
        return value.tolist()
    return value


def read_records(path: str | Path, topics: Iterable[str] | None = None) -> list[Record]:
    """Decode every message (or those on ``topics``) with mcap_ros2, as dicts."""
    path = Path(path)
    _check(path)
    wanted = None if topics is None else list(topics)
    out: list[Record] = []
    with open(path, "rb") as stream:
        reader = _open_reader(stream, path, decoders=True)
        try:
            for schema, channel, _message, decoded in reader.iter_decoded_messages(
                    topics=wanted, log_time_order=True):
                out.append(Record(channel.topic, schema.name if schema else "",
                                  _message.log_time, plain(decoded)))
        except Exception as exc:  # a corrupt file raises many kinds (struct, zstd, OS)
            raise McapReadError(f"{path}: corrupt MCAP file ({exc})") from None
    return out


def read_metadata(path: str | Path) -> dict[str, str]:
    path = Path(path)
    _check(path)
    with open(path, "rb") as stream:
        reader = _open_reader(stream, path)
        try:
            for record in reader.iter_metadata():
                if record.name == METADATA_NAME:
                    return dict(record.metadata)
        except Exception as exc:  # a corrupt file raises many kinds (struct, zstd, OS)
            raise McapReadError(f"{path}: corrupt MCAP file ({exc})") from None
    return {}


def read_trajectory_with_info(path: str | Path) -> tuple[Trajectory, dict[str, Any]]:
    """The Trajectory of a file and the data document's other fields (id, stamp, namespace)."""
    records = read_records(path, topics=[DATA_TOPIC])
    if not records:
        raise McapReadError(f"{path}: no {DATA_TOPIC} message: not a traj_gen trajectory file")
    try:
        traj, data = trajectory_from_json(records[-1].message["data"])
    except (ValueError, KeyError, TypeError) as exc:
        raise McapReadError(f"{path}: trajectory data unreadable ({exc})") from None
    info = {k: v for k, v in data.items()
            if k not in ("arrays", "extras", "request", "stages", "problem_size",
                         "verification", "coordinates", "joints", "feet")}
    traj.source_path = str(path)  # as Trajectory.load does: the file it came from
    return traj, info


def read_trajectory(path: str | Path) -> Trajectory:
    """Turn a recorded MCAP file back into the Trajectory it was written from, exactly."""
    return read_trajectory_with_info(path)[0]
