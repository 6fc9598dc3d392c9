"""Wheel odometry from a ROS bag (``nav_msgs/Odometry``) as a rough :class:`GroundTruth` reference.

rosbags is imported inside :func:`read_odometry_truth`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from imunav.errors import ReaderError
from imunav.records import GroundTruth


def read_odometry_truth(path: str | Path, topic: str) -> GroundTruth:
    """The pose of ``nav_msgs/Odometry`` messages on ``topic``, at their header stamps.

    Messages are sorted by stamp and repeated stamps dropped (first kept). The attitude is
    dropped (None) when any quaternion is far from unit norm (< 0.5, e.g. all zeros).

    Parameters
    ----------
    path : str or Path
        A ROS 1 ``.bag`` or a ROS 2 bag.
    topic : str
        The odometry topic, e.g. ``/husky_velocity_controller/odom``.

    Returns
    -------
    GroundTruth
        ``t_s`` (n,) header stamps, s; ``pos_w_m`` (n, 3) in the odometry frame, m;
        ``quat_wxyz`` (n, 4) or None.

    Raises
    ------
    ReaderError
        No message on ``topic`` (the message names the topics the bag has).
    """
    from rosbags.highlevel import AnyReader

    p = Path(path)
    t: list[float] = []
    pos: list[list[float]] = []
    quat: list[list[float]] = []
    with AnyReader([p]) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        if not conns:  # rosbags reads every connection when given none
            topics = ", ".join(sorted({c.topic for c in reader.connections}))
            raise ReaderError(f"{p}: no message on {topic!r}; topics: {topics}")
        for conn, _t_ns, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            stamp = msg.header.stamp
            pp, q = msg.pose.pose.position, msg.pose.pose.orientation
            t.append(stamp.sec + stamp.nanosec * 1e-9)
            pos.append([pp.x, pp.y, pp.z])
            quat.append([q.w, q.x, q.y, q.z])
    if not t:
        raise ReaderError(f"{p}: no message on {topic!r}")
    ta = np.asarray(t)
    order = np.argsort(ta, kind="stable")
    ta = ta[order]
    keep = np.concatenate(([True], np.diff(ta) > 0))
    q_arr: np.ndarray | None = np.asarray(quat)[order][keep]
    if q_arr is not None and np.any(np.linalg.norm(q_arr, axis=1) < 0.5):
        q_arr = None
    return GroundTruth(
        t_s=ta[keep],
        pos_w_m=np.asarray(pos)[order][keep],
        quat_wxyz=q_arr,
        meta={"source": f"{p.name} {topic} (wheel odometry)"},
    )


__all__ = ["read_odometry_truth"]
