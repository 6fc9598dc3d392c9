"""The run summary: what the CLI prints and ``--summary out.json`` writes."""

from __future__ import annotations

from typing import Any

import numpy as np

from imunav.records import ImuLog, Trajectory


def run_summary(log: ImuLog, traj: Trajectory) -> dict[str, Any]:
    """Samples, rate, duration, static period, biases, end point, distance, share at rest."""
    dt = np.diff(log.t_s)
    out: dict[str, Any] = {
        "source": log.meta.get("source"),
        "format": log.meta.get("format"),
        "method": traj.method,
        "samples": len(log),
        "rate_hz": log.rate_hz,
        "dt_jitter_s": float(np.std(dt)),
        "duration_s": log.duration_s,
        "navigated_samples": len(traj),
        "final_pos_w_m": traj.pos_w_m[-1].tolist(),
        "final_euler_deg": np.degrees(traj.euler_rad[-1]).tolist(),
        "distance_m": traj.path_length_m,
        "straight_line_m": float(np.linalg.norm(traj.pos_w_m[-1] - traj.pos_w_m[0])),
        "stationary_share": float(np.mean(traj.stationary)),
        "detector": traj.meta.get("detector"),
        "warnings": list(dict.fromkeys([*log.meta.get("warnings", []), *traj.meta.get("warnings", [])])),
        "gaps": [list(map(float, g)) for g in log.meta.get("gaps", [])],
    }
    if traj.meta.get("aiding"):
        out["aiding"] = traj.meta["aiding"]
    if traj.meta.get("detrending"):
        out["detrending"] = dict(traj.meta["detrending"])
    if traj.meta.get("motion_gravity"):  # the paper filters' gravity aiding in motion (opt-in)
        out["motion_gravity"] = dict(traj.meta["motion_gravity"])
    rest = traj.meta.get("rest_samples")
    if rest:  # eskf: what became of the detector's rest candidates
        out["rest_samples"] = dict(rest)
    updates = traj.meta.get("eskf_updates")
    aided = ("drag_accepted", "drag_rejected", "vertical_prior_updates")
    if updates and any(updates.get(k) for k in aided):  # only when flight aiding was asked for
        out["flight"] = {k: updates[k] for k in _FLIGHT_KEYS if k in updates}
    if traj.valid is not None and traj.unaided_s is not None:
        out["valid_share"] = float(np.mean(traj.valid))
        out["longest_unaided_s"] = float(np.max(traj.unaided_s))
    if traj.pos_std_m is not None:
        out["final_pos_std_m"] = float(np.sqrt(np.sum(np.square(traj.pos_std_m[-1]))))
    if traj.vel_std_mps is not None:
        out["final_vel_std_mps"] = float(np.sqrt(np.sum(np.square(traj.vel_std_mps[-1]))))
    if traj.calibration is not None:
        out["calibration"] = traj.calibration.as_dict()
    if traj.gyro_bias_b_radps is not None:
        out["final_gyro_bias_b_radps"] = traj.gyro_bias_b_radps[-1].tolist()
    if traj.accel_bias_w_mps2 is not None:
        out["final_accel_bias_w_mps2"] = traj.accel_bias_w_mps2[-1].tolist()
    return out


#: The error-state filter's flight counters the summary reports (``Trajectory.meta["eskf_updates"]``).
_FLIGHT_KEYS = ("takeoffs", "landings", "drag_accepted", "drag_rejected", "vertical_prior_updates")


def format_summary(summary: dict[str, Any]) -> str:
    """A short human-readable block of the summary."""

    def vec(v: list[float], fmt: str = "{:+.4f}") -> str:
        return "(" + ", ".join(fmt.format(x) for x in v) + ")"

    lines = [
        f"input      {summary.get('source') or '-'} [{summary.get('format') or '-'}]",
        f"samples    {summary['samples']} at {summary['rate_hz']:.1f} Hz, {summary['duration_s']:.2f} s"
        f" (dt jitter {summary['dt_jitter_s'] * 1e3:.3f} ms)",
        f"method     {summary['method']}",
    ]
    cal = summary.get("calibration")
    if cal:
        lines += [
            f"static     {cal['start_s']:.3f}..{cal['stop_s']:.3f} s ({cal['n_samples']} samples),"
            f" gravity {cal['gravity_mps2']:.4f} m/s^2,"
            f" level roll/pitch {vec(cal['euler0_deg'][:2], '{:+.2f}')} deg",
            f"gyro bias  {vec(cal['gyro_bias_b_radps'], '{:+.5f}')} rad/s,"
            f" noise std {vec(cal['gyro_std_b_radps'], '{:.5f}')} rad/s",
            f"accel std  {vec(cal['accel_std_b_mps2'], '{:.4f}')} m/s^2",
        ]
    lines += [
        f"final pos  {vec(summary['final_pos_w_m'])} m (world), attitude "
        f"{vec(summary['final_euler_deg'], '{:+.2f}')} deg",
        f"distance   {summary['distance_m']:.3f} m travelled, {summary['straight_line_m']:.3f} m from start",
        f"stationary {100 * summary['stationary_share']:.1f} % of the time"
        + (f" (rest detector {summary['detector']})" if summary.get("detector") else ""),
    ]
    if "aiding" in summary:
        lines.append(f"aiding     {summary['aiding']}")
    if "rest_samples" in summary:
        r = summary["rest_samples"]
        lines.append(
            f"rest       {r.get('candidates', 0)} candidate samples (detector): {r.get('accepted', 0)} "
            f"accepted, {r.get('forced', 0)} forced, {r.get('rejected', 0)} refused by the filter, "
            f"{r.get('turn_accepted', 0)} turns in place; longest refused rest "
            f"{r.get('longest_refused_s', 0.0):.2f} s"
        )
    if "detrending" in summary:
        d = summary["detrending"]
        kept = d["kept_filtered"]
        lines.append(
            f"detrending {d['segments']} moving segment(s) detrended offline"
            + (
                f"; {kept} longer than {d['max_s']:g} s (up to {d['longest_kept_s']:.1f} s) keep "
                "the filtered velocity (ZvcSettings.max_detrend_s)"
                if kept
                else ""
            )
        )
    if "motion_gravity" in summary:
        g = summary["motion_gravity"]
        lines.append(
            f"in motion  {g['accepted']} samples taken as gravity (|f| near g), "
            f"{g['rejected']} refused by the innovation gate"
        )
    if "flight" in summary:
        f = summary["flight"]
        lines.append(
            f"flight     {f.get('takeoffs', 0)} take-off(s), {f.get('landings', 0)} landing(s); drag updates "
            f"{f.get('drag_accepted', 0)} accepted, {f.get('drag_rejected', 0)} rejected by the gate; "
            f"vertical-speed prior {f.get('vertical_prior_updates', 0)} updates"
        )
    if "valid_share" in summary:
        std = summary.get("final_pos_std_m")
        lines.append(
            f"validity   valid {100 * summary['valid_share']:.1f} % of the time; longest unaided "
            f"{summary['longest_unaided_s']:.2f} s"
            + (f"; final position std {std:.3g} m" if std is not None else "")
            + (
                f", velocity std {summary['final_vel_std_mps']:.3g} m/s"
                if "final_vel_std_mps" in summary
                else ""
            )
        )
    if summary["gaps"]:
        lines.append(f"gaps       {len(summary['gaps'])} flagged (first at {summary['gaps'][0][0]:.3f} s)")
    lines += [f"warning    {w}" for w in summary.get("warnings", [])]
    return "\n".join(lines)
