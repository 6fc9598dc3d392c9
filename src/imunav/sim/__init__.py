"""IMU simulator: smooth motions -> averaged IMU samples with MEMS sensor errors, plus ground truth.

Pieces (one module each):

* :mod:`~imunav.sim.motion` -- :class:`Motion` (rest pose + minimum-snap ramps; quadrotor thrust mode);
* :mod:`~imunav.sim.quad` -- :class:`Quadrotor` (attitude from the thrust vector; rotor drag, IMU lever
  arm, rotor frame) flying a :class:`~imunav.sim.motion.Motion` path or a never-stopping :class:`SinesPath`;
* :mod:`~imunav.sim.flights` -- quadrotor flights drawn per seed (minimum-jerk moves, yaw, legs, long flight);
* :mod:`~imunav.sim.errors` -- :class:`SensorErrors` / :class:`TriadErrors` (paper eq. 1, 2 + datasheet);
* :mod:`~imunav.sim.scenarios` -- :data:`SCENARIOS`, the paper's three tests and quadrotor manoeuvres;
* :mod:`~imunav.sim.generate` -- :func:`simulate` (anti-aliasing average of a >= 2 kHz internal signal);
* :mod:`~imunav.sim.io` -- :func:`write_simulation` (EuRoC csv, TUM, CSV, JSON).

Example
-------
>>> from imunav.sim import SensorErrors, simulate
>>> log, truth = simulate("paper-translation", errors=SensorErrors.paper(), seed=1)
>>> len(log), truth.pos_w_m[-1].round(6).tolist()
(713, [2.0, 1.0, 0.0])
"""

from __future__ import annotations

from imunav.sim.errors import SensorErrors, TriadErrors, TriadRealisation
from imunav.sim.generate import STATIONARY_KEY, CleanSignals, clean_signals, sample_times, simulate
from imunav.sim.io import write_simulation
from imunav.sim.motion import Motion, MotionLike, Ramp
from imunav.sim.quad import Quadrotor, SinesPath
from imunav.sim.scenarios import SCENARIOS, ScenarioEntry, get_scenario

__all__ = [
    "SCENARIOS",
    "STATIONARY_KEY",
    "CleanSignals",
    "Motion",
    "MotionLike",
    "Quadrotor",
    "Ramp",
    "ScenarioEntry",
    "SensorErrors",
    "SinesPath",
    "TriadErrors",
    "TriadRealisation",
    "clean_signals",
    "get_scenario",
    "sample_times",
    "simulate",
    "write_simulation",
]
