"""Run an episode and collect its time series and metrics.

:func:`run_episode` simulates ``warmup + duration`` seconds of the closed loop and records the
last ``duration`` seconds at the control rate. :class:`Episode` holds the series (convertible
to a pandas DataFrame) and computes the paper's figures on them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

import cpg

from ._jit import fast_entry, have_numba
from .controller import Controller
from .plants import PlantOutput, TickInput, make_plant
from .plants.kinematic import new_kinematic_state
from .scenario import Scenario
from .state import Phase, new_recorder

__all__ = ["Episode", "EpisodeMetrics", "run_episode"]

#: the window of :attr:`EpisodeMetrics.late_rotation` [s]
LATE_WINDOW = 8.0
#: the window over which :attr:`EpisodeMetrics.recovery_time` measures the rotation rate [s]
RECOVERY_WINDOW = 2.0
#: stands for NaN in :meth:`EpisodeMetrics._key` (NaN != NaN, and its hash is per object)
_NAN = ("nan",)


@dataclass(frozen=True)
class EpisodeMetrics:
    """Figures of an episode, measured on the recorded (post-warm-up) cycles of N1.

    Attributes
    ----------
    cycle, contact_period, non_contact_period : float
        Mean cycle of the N1 contact command (A to C), contact period (A to B) and
        non-contact period (B to C) [s].
    rotation_per_cycle : float
        Mean object rotation between successive N1 contact commands [rad].
    n_cycles : int
        Complete cycles measured.
    slip_fraction : float
        Fraction of holding finger-ticks with slip above 1 mm/s.
    peak_normal_force : float
        Largest normal force of any finger [N] (NaN for the kinematic plant).
    gfo_infeasible : int
        Control ticks whose grasp force optimisation was infeasible.
    joint1_peak : float
        Largest joint-1 angle of finger 1 [rad].
    dropped : bool
        The object was dropped during the recording (a free object on the mujoco plant: moved
        more than 30 mm from where it was first held, tilted more than 15 deg, or touched by
        no finger for 3 ticks; :mod:`sim2d.plants.mujoco_`). Always False for an object on a shaft.
    on_support : float
        Fraction of the recorded ticks in which the mujoco plant's free object still rested on
        its stand (before the first hand-over: not yet held, so neither droppable nor turning
        freely). 0 for the other plants and after a warm-up.
    late_rotation : float
        Object rotation over the last ``LATE_WINDOW`` (8 s) of the recording [rad] (NaN if the
        recording is shorter): whether the object still turns at the end (the disturbance
        benchmark's survival test compares it with an undisturbed episode's).
    recovery_time : float
        Seconds from the end of the last disturbance inside the recording until the object turns
        again at half its mean rate before the first one, measured over ``RECOVERY_WINDOW`` (2 s)
        windows [s]; 0 if it never slowed, NaN without a disturbance in the recording, with too
        little recording before it, or if it never recovers.

    Notes
    -----
    Equality is field by field with NaN equal to NaN (a figure undefined in both, such as the
    kinematic plant's peak force or the cycle of an episode without one), so the metrics of two
    runs of the same scenario compare equal; the hash agrees with it (the metrics stay hashable).
    """

    cycle: float
    contact_period: float
    non_contact_period: float
    rotation_per_cycle: float
    n_cycles: int
    slip_fraction: float
    peak_normal_force: float
    gfo_infeasible: int
    joint1_peak: float
    dropped: bool = False
    on_support: float = 0.0
    late_rotation: float = math.nan
    recovery_time: float = math.nan

    def as_dict(self) -> dict[str, float]:
        """Plain mapping (for tables)."""
        return dict(self.__dict__)

    def _key(self) -> tuple[Any, ...]:
        """Field values with every NaN replaced by one marker (what equality and the hash compare)."""
        values = (getattr(self, f.name) for f in fields(self))
        return tuple(_NAN if isinstance(v, float) and math.isnan(v) else v for v in values)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, EpisodeMetrics) or other.__class__ is not self.__class__:
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())


@dataclass(frozen=True)
class Episode:
    """Recorded closed-loop episode (arrays indexed by control tick ``K``).

    Attributes
    ----------
    scenario : Scenario
        What was simulated.
    t : ndarray, shape (K,)
        Time [s] from the start of the recording.
    u, y, S : ndarray, shape (K, 2)
        Neuron states, outputs and feedback.
    omega_cmd, omega : ndarray, shape (K,)
        Commanded (Eq 12) and actual object angular velocity [rad/s].
    angle : ndarray, shape (K,)
        Object angle [rad].
    q : ndarray, shape (K, F, 3)
        Commanded joint angles [rad].
    q_measured : ndarray, shape (K, F, 3)
        Joint angles the IK gives for the plant's actual fingertips [rad] (what the feedback
        reads with ``joint_angles = "measured"``).
    phase : ndarray of int, shape (K, 2)
        :class:`~sim2d.controller.Phase` of each group.
    contact : ndarray of bool, shape (K, F)
        Fingers touching the object.
    tips : ndarray, shape (K, F, 3)
        Fingertip positions [m].
    normal_force, tangential_force, slip : ndarray, shape (K, F)
        Contact forces [N] and slip speeds [m/s].
    gfo_ok : ndarray of bool, shape (K,)
        Grasp force optimisation feasible.
    grip : ndarray, shape (K,)
        The slip reflex's factor on the holding fingers' normal forces (1: not raised).
    paused : ndarray of bool, shape (K,)
        The contact response held the CPG and Eq 12 (a holding finger had lost contact).
    wall_time : dict
        Seconds spent in ``controller``, ``plant`` and ``cpg`` (:meth:`loop_time` is their
        sum; ``cpg`` includes the measured angles and the recording); further keys break a part
        down: ``compiled loop`` or ``python loop`` (the kinematic episode in one call, counted as
        controller), ``gfo`` and ``physics`` (pymunk plant, parts of ``plant``).
    counts : dict
        Event counts, e.g. ``gfo_solves`` (grasp force optimisations actually solved).
    object_position : ndarray, shape (K, 3)
        Position of the object's centre [m] (constant for the planar plants).
    object_tilt : ndarray, shape (K,)
        Angle between the object's axis and z [rad] (0 for the planar plants).
    torsion : ndarray, shape (K, F)
        Torsional moment of each contact about its normal [N m] (NaN where not modelled).
    dropped : ndarray of bool, shape (K,)
        The object has been dropped by tick ``k`` (sticky; see :class:`EpisodeMetrics`).
    supported : ndarray of bool, shape (K,)
        The object still rested on its stand (:class:`EpisodeMetrics`, ``on_support``).
    plant_qpos : ndarray, shape (K, nq), or None
        The mujoco plant's ``qpos`` at every tick (what :func:`sim2d.render.save_gif` renders);
        None for the other plants.
    """

    scenario: Scenario
    t: NDArray[np.float64]
    u: NDArray[np.float64]
    y: NDArray[np.float64]
    S: NDArray[np.float64]
    omega_cmd: NDArray[np.float64]
    omega: NDArray[np.float64]
    angle: NDArray[np.float64]
    q: NDArray[np.float64]
    q_measured: NDArray[np.float64]
    phase: NDArray[np.int64]
    contact: NDArray[np.bool_]
    tips: NDArray[np.float64]
    normal_force: NDArray[np.float64]
    tangential_force: NDArray[np.float64]
    slip: NDArray[np.float64]
    grip: NDArray[np.float64]
    paused: NDArray[np.bool_]
    gfo_ok: NDArray[np.bool_]
    wall_time: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    object_position: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    object_tilt: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    torsion: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))
    dropped: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    supported: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, bool))
    plant_qpos: NDArray[np.float64] | None = None

    def loop_time(self) -> float:
        """Wall time of the closed loop [s]: controller + plant + CPG."""
        return sum(self.wall_time.get(k, 0.0) for k in ("controller", "plant", "cpg"))

    def metrics(self, skip_cycles: int = 0) -> EpisodeMetrics:
        """Paper figures on the recorded cycles (drop ``skip_cycles`` more at the start)."""
        st = cpg.cycle_stats(self.t, self.u, 0, skip_cycles=skip_cycles)
        rot = np.interp(st.starts, self.t, self.angle) if st.n_cycles else np.zeros(0)
        ends = st.starts + st.periods
        rot_end = np.interp(ends, self.t, self.angle) if st.n_cycles else np.zeros(0)
        per = float(np.mean(rot_end - rot)) if st.n_cycles else float("nan")
        hold = self.contact
        slips = (self.slip > 1e-3) & hold
        slip_frac = float(slips.sum() / max(1, hold.sum()))
        nf = self.normal_force
        peak = float(np.nanmax(nf)) if np.any(np.isfinite(nf)) else float("nan")
        return EpisodeMetrics(
            st.period,
            st.on_time,
            st.off_time,
            per,
            st.n_cycles,
            slip_frac,
            peak,
            int((~self.gfo_ok).sum()),
            float(self.q[:, 0, 0].max()),
            bool(self.dropped.any()),
            float(self.supported.mean()) if self.supported.size else 0.0,
            self._late_rotation(),
            self._recovery_time(),
        )

    def _late_rotation(self) -> float:
        """Rotation over the recording's last ``LATE_WINDOW`` seconds [rad] (NaN if it is shorter)."""
        dt = self.scenario.control_period
        k = int(round(LATE_WINDOW / dt))
        if self.angle.size <= k:
            return math.nan
        return float(self.angle[-1] - self.angle[-1 - k])

    def _recovery_time(self) -> float:
        """See :class:`EpisodeMetrics` (``recovery_time``)."""
        sc = self.scenario
        start = sc.warmup_ticks * sc.control_period  # episode time of the recording's first tick (minus one)
        inside = [d for d in sc.disturbances if start <= d.t < start + self.t[-1]]
        if not inside:
            return math.nan
        t_first = min(d.t for d in inside) - start
        t_last = max(d.end for d in inside) - start
        before = self.t <= t_first
        if self.t[before].size < 2 or self.t[before][-1] - self.t[0] < RECOVERY_WINDOW:
            return math.nan
        rate = (np.interp(t_first, self.t, self.angle) - self.angle[0]) / (t_first - self.t[0])
        k = int(round(RECOVERY_WINDOW / sc.control_period))
        for i in np.flatnonzero(self.t >= t_last):
            if i + k >= self.angle.size:
                break
            if (self.angle[i + k] - self.angle[i]) / RECOVERY_WINDOW >= 0.5 * rate:
                return float(max(0.0, self.t[i] - t_last))
        return math.nan

    def to_dataframe(self) -> Any:
        """Return the series as a pandas DataFrame, one row per control tick (``sweep`` extra)."""
        import pandas as pd

        cols: dict[str, Any] = {
            "t": self.t,
            "omega_cmd": self.omega_cmd,
            "omega": self.omega,
            "angle": self.angle,
            "gfo_ok": self.gfo_ok,
            "object_x": self.object_position[:, 0],
            "object_y": self.object_position[:, 1],
            "object_z": self.object_position[:, 2],
            "object_tilt": self.object_tilt,
            "dropped": self.dropped,
            "supported": self.supported,
        }
        for k in range(2):
            cols[f"u{k + 1}"] = self.u[:, k]
            cols[f"y{k + 1}"] = self.y[:, k]
            cols[f"S{k + 1}"] = self.S[:, k]
            cols[f"phase{k + 1}"] = [Phase(p).name for p in self.phase[:, k]]
        for i in range(self.q.shape[1]):
            for j in range(3):
                cols[f"q{i + 1}_{j + 1}"] = self.q[:, i, j]
            cols[f"contact{i + 1}"] = self.contact[:, i]
            cols[f"fn{i + 1}"] = self.normal_force[:, i]
            cols[f"ft{i + 1}"] = self.tangential_force[:, i]
            cols[f"slip{i + 1}"] = self.slip[:, i]
            cols[f"torsion{i + 1}"] = self.torsion[:, i]
        return pd.DataFrame(cols)


def _wall_time(plant: Any, t_ctl: float, t_plant: float, t_cpg: float) -> dict[str, float]:
    """Seconds per part; a plant with ``timing`` (pymunk) also splits off GFO and physics."""
    out = {"controller": t_ctl, "plant": t_plant, "cpg": t_cpg}
    out.update({k: float(v) for k, v in getattr(plant, "timing", {}).items()})
    return out


def _counts(plant: Any) -> dict[str, int]:
    """Event counts of a plant (``gfo_solves`` for pymunk)."""
    return {"gfo_solves": int(plant.gfo_solves)} if hasattr(plant, "gfo_solves") else {}


def _run_kinematic(ctl: Controller, n_warm: int, K: int) -> Episode:
    """Run the kinematic episode in one call of :func:`sim2d.tick.run_kinematic` (compiled or Python)."""
    rec = new_recorder(K, ctl.n_fingers)
    plant = new_kinematic_state(ctl.state.tips)
    t0 = time.perf_counter()
    ctl.tick.run_kinematic(n_warm, ctl.state, ctl.hand, ctl.settings, ctl.oscillator, rec, plant)
    el = time.perf_counter() - t0
    key = "compiled loop" if ctl.compiled else "python loop"
    wall = {"controller": el, "plant": 0.0, "cpg": 0.0, key: el}
    return _episode(ctl.scenario, rec, wall, {}, _Extras(K, ctl.n_fingers, ctl.scenario, torsion=math.nan))


class _Extras:
    """The series a plant reports beside the tick's recorder: object pose, torsion, drop, qpos."""

    def __init__(self, K: int, F: int, sc: Scenario, torsion: float = 0.0, nq: int = 0) -> None:
        self.object_position = np.zeros((K, 3))
        self.object_position[:, 2] = sc.hand.grasp_height  # where the planar plants' object stays
        self.object_tilt = np.zeros(K)
        self.torsion = np.full((K, F), torsion)
        self.dropped = np.zeros(K, bool)
        self.supported = np.zeros(K, bool)
        self.plant_qpos = np.zeros((K, nq)) if nq else None

    def record(self, k: int, out: PlantOutput, qpos: Any) -> None:
        """Keep tick ``k``'s values of the plant output ``out`` (and the mujoco plant's ``qpos``)."""
        self.object_position[k] = out.object_position
        self.object_tilt[k] = out.object_tilt
        if out.torsion.size:
            self.torsion[k] = out.torsion
        else:
            self.torsion[k] = math.nan
        self.dropped[k] = out.dropped
        self.supported[k] = out.supported
        if self.plant_qpos is not None:
            self.plant_qpos[k] = qpos

    def fields(self) -> dict[str, Any]:
        """Keyword arguments of :class:`Episode`."""
        return dict(vars(self))


def _run_with_plant(ctl: Controller, n_warm: int, K: int) -> Episode:
    """Run the closed loop around a physics plant: the tick's two halves around ``plant.step``.

    The halves are :class:`Controller`'s (``control`` / ``advance``), called through numba's entry
    points typed once (:func:`~sim2d._jit.fast_entry`): the built-in plants' outputs have fixed
    types, so the dispatcher's per-call check is skipped (docs/architecture.md, "cpg and sim2d").
    """
    sc = ctl.scenario
    plant = make_plant(sc)
    rec = new_recorder(K, ctl.n_fingers)
    data = getattr(plant, "data", None)  # the mujoco plant's MjData: its qpos is recorded
    extras = _Extras(K, ctl.n_fingers, sc, nq=0 if data is None else len(data.qpos))
    st, hand, c, osc = ctl.state, ctl.hand, ctl.settings, ctl.oscillator
    tips, hold, w_cmd, grip = st.tips, st.hold, st.w_cmd, st.grip
    control = fast_entry(ctl.tick.control_tick, 0.0, st, hand, c)
    sample = TickInput(0.0, 0.0, hold, st.S, st.S, st.S, True, tips, st.S)  # (the types after_plant is given)
    after = fast_entry(ctl.tick.after_plant, 0, st, hand, c, osc, rec, sample)
    dt = c.period
    t_ctl = t_plant = t_cpg = 0.0
    clock = time.perf_counter
    for n in range(n_warm + K):
        c0 = clock()
        control(n * dt, st, hand, c)
        c1 = clock()
        o = plant.step(tips, hold, float(w_cmd[0]), float(grip[0]))
        c2 = clock()
        out = o.as_tick_input()
        after(n - n_warm, st, hand, c, osc, rec, out)
        if n >= n_warm:
            extras.record(n - n_warm, o, None if data is None else data.qpos)
        c3 = clock()
        t_ctl += c1 - c0
        t_plant += c2 - c1
        t_cpg += c3 - c2
    return _episode(sc, rec, _wall_time(plant, t_ctl, t_plant, t_cpg), _counts(plant), extras)


def _episode(sc: Scenario, rec: Any, wall: dict[str, float], counts: dict[str, int], extras: _Extras) -> Episode:
    K = rec.omega.shape[0]
    t_rec = sc.control_period * np.arange(K, dtype=float) + sc.control_period
    return Episode(sc, t_rec, wall_time=wall, counts=counts, **rec._asdict(), **extras.fields())


def run_episode(scenario: Scenario, fast: bool | None = None) -> Episode:
    """Simulate one episode (see module docstring).

    Parameters
    ----------
    scenario : Scenario
        What to simulate.
    fast : bool, optional
        Run the control tick compiled with numba (extra ``fast``): the whole closed loop in
        one call for the kinematic plant, the tick's two halves around ``plant.step`` for the
        pymunk plant. ``False`` runs the very same functions as plain Python. Default:
        compiled whenever numba is installed.
    """
    sc = scenario
    if fast and not have_numba():
        from .errors import ScenarioError

        raise ScenarioError("fast", fast, "True only with numba installed (pip extra 'fast')")
    ctl = Controller(sc, fast=fast)
    n_warm, K = sc.warmup_ticks, sc.recorded_ticks  # the counts the scenario's work bounds checked
    if sc.plant == "kinematic":
        return _run_kinematic(ctl, n_warm, K)
    return _run_with_plant(ctl, n_warm, K)
