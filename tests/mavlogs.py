"""MAVLink test material made with pymavlink: IMU packets of a log, and tlogs of them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from imunav.records import ImuLog

FLU_TO_FRD = np.array([1.0, -1.0, -1.0])
MG = 9.80665e-3


def encoder(system: int = 1) -> object:
    """A pymavlink v2 ``common`` encoder (``msg.pack(encoder)`` gives the packet bytes)."""
    from pymavlink.dialects.v20 import common

    return common.MAVLink(None, srcSystem=system, srcComponent=1)


def imu_packets(
    log: ImuLog, kind: str = "HIGHRES_IMU", *, imu_id: int = 0, t0_us: int = 5_000_000, system: int = 1
) -> tuple[list[bytes], np.ndarray]:
    """One packet per sample of ``log`` (FLU, SI) as ``kind`` from an FRD vehicle; and the raw stamps.

    Stamps are ``t0_us + round(t_s * 1e6)`` us (ms for SCALED_IMU*, which wraps the uint32 field).
    """
    mav = encoder(system)
    gyro = np.asarray(log.gyro_b_radps) * FLU_TO_FRD
    accel = np.asarray(log.accel_b_mps2) * FLU_TO_FRD
    stamps_us = t0_us + np.round(np.asarray(log.t_s) * 1e6).astype(np.int64)
    out: list[bytes] = []
    raw_stamps = []
    for k in range(len(log)):
        g, a = gyro[k], accel[k]
        if kind == "HIGHRES_IMU":
            msg = mav.highres_imu_encode(  # type: ignore[attr-defined]
                int(stamps_us[k]),
                *map(float, a),
                *map(float, g),
                0.0,
                0.0,
                0.0,
                1013.0,
                0.0,
                0.0,
                25.0,
                0x3F,
                imu_id,
            )
            raw_stamps.append(int(stamps_us[k]))
        elif kind == "RAW_IMU":
            msg = mav.raw_imu_encode(  # type: ignore[attr-defined]
                int(stamps_us[k]),
                *(round(x / MG) for x in a),
                *(round(x * 1e3) for x in g),
                0,
                0,
                0,
                imu_id,
            )
            raw_stamps.append(int(stamps_us[k]))
        else:
            ms = int(stamps_us[k] // 1000) % 2**32
            fn = getattr(mav, kind.lower() + "_encode")
            msg = fn(ms, *(round(x / MG) for x in a), *(round(x * 1e3) for x in g), 0, 0, 0)
            raw_stamps.append(ms)
        out.append(bytes(msg.pack(mav)))
        mav.seq = (mav.seq + 1) % 256  # type: ignore[attr-defined]
    return out, np.array(raw_stamps)


def heartbeat(system: int = 1) -> bytes:
    """A HEARTBEAT packet (a message the IMU reader must skip)."""
    mav = encoder(system)
    return bytes(mav.heartbeat_encode(2, 12, 0, 0, 0).pack(mav))  # type: ignore[attr-defined]


def write_tlog(path: Path, packets: list[bytes], *, wall0_s: float = 1.7e9, rate_hz: float = 200.0) -> Path:
    """Write ``packets`` as a tlog: 8-byte big-endian wall-clock us, then the packet."""
    with path.open("wb") as fh:
        for k, pkt in enumerate(packets):
            fh.write(round((wall0_s + k / rate_hz) * 1e6).to_bytes(8, "big"))
            fh.write(pkt)
    return path


def float32_log(log: ImuLog) -> ImuLog:
    """``log`` with the readings rounded to float32 (what HIGHRES_IMU carries) and stamps to us."""
    t = np.round(np.asarray(log.t_s) * 1e6) / 1e6
    g = np.asarray(log.gyro_b_radps).astype(np.float32).astype(np.float64)
    a = np.asarray(log.accel_b_mps2).astype(np.float32).astype(np.float64)
    return ImuLog(t, g, a, dict(log.meta))
