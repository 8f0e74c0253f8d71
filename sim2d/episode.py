"""Run an episode and collect its time series and metrics.

:func:`run_episode` simulates ``warmup + duration`` seconds of the closed loop and records the
last ``duration`` seconds at the control rate. :class:`Episode` holds the series (convertible
to a pandas DataFrame) and computes the paper's figures on them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

import cpg

from .controller import Controller, Phase
from .plants import make_plant
from .scenario import Scenario

__all__ = ["Episode", "EpisodeMetrics", "run_episode"]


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

    def as_dict(self) -> dict[str, float]:
        """Plain mapping (for tables)."""
        return dict(self.__dict__)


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
        Joint angles [rad].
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
    wall_time : dict
        Seconds spent in ``controller``, ``plant`` and ``cpg`` (:meth:`loop_time` is their
        sum); further keys break a part down: ``compiled loop`` (the kinematic kernel, counted
        as controller), ``gfo`` and ``physics`` (pymunk plant, parts of ``plant``).
    counts : dict
        Event counts, e.g. ``gfo_solves`` (grasp force optimisations actually solved).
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
    phase: NDArray[np.int64]
    contact: NDArray[np.bool_]
    tips: NDArray[np.float64]
    normal_force: NDArray[np.float64]
    tangential_force: NDArray[np.float64]
    slip: NDArray[np.float64]
    gfo_ok: NDArray[np.bool_]
    wall_time: dict[str, float] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)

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
        )

    def to_dataframe(self) -> Any:
        """Return the series as a pandas DataFrame, one row per control tick (``sweep`` extra)."""
        import pandas as pd

        cols: dict[str, Any] = {
            "t": self.t,
            "omega_cmd": self.omega_cmd,
            "omega": self.omega,
            "angle": self.angle,
            "gfo_ok": self.gfo_ok,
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
        return pd.DataFrame(cols)


def _recorders(K: int, F: int) -> dict[str, NDArray[Any]]:
    """Empty per-tick series of an :class:`Episode` (``K`` ticks, ``F`` fingers)."""
    return {
        "u": np.empty((K, 2)),
        "y": np.empty((K, 2)),
        "S": np.empty((K, 2)),
        "omega_cmd": np.empty(K),
        "omega": np.empty(K),
        "angle": np.empty(K),
        "q": np.empty((K, F, 3)),
        "phase": np.empty((K, 2), np.int64),
        "contact": np.empty((K, F), bool),
        "tips": np.empty((K, F, 3)),
        "normal_force": np.full((K, F), np.nan),
        "tangential_force": np.full((K, F), np.nan),
        "slip": np.empty((K, F)),
        "gfo_ok": np.ones(K, bool),
    }


def _have_numba() -> bool:
    import importlib.util

    return importlib.util.find_spec("numba") is not None


def _compiled_args(sc: Scenario, ctl: Controller) -> dict[str, Any]:
    """Constants and a fresh state for the kernels of :mod:`sim2d._fastloop`."""
    from . import _fastloop

    g = sc.hand
    p = sc.cpg
    geo = np.array(
        [
            g.l1,
            g.l2,
            g.l3,
            g.grasp_height,
            sc.radius,
            sc.approach_distance,
            sc.approach_speed,
            sc.release_speed,
            sc.back_speed,
            sc.control_period,
        ]
    )
    fst, fvec, gst, phase, hold, scal, uu, vv = _fastloop.new_state(ctl.state.u, ctl.state.v, ctl.q_init, ctl.tips)
    return {
        "cpg_par": np.array([1 / p.tau, 1 / p.tau_prime, p.beta, p.u0]),
        "W": np.ascontiguousarray(ctl.net.weights),
        "geo": geo,
        "bases": np.ascontiguousarray(g.base_positions),
        "frames": np.ascontiguousarray(g.base_frames),
        "framesT": np.ascontiguousarray(np.transpose(g.base_frames, (0, 2, 1))),
        "lo": np.array(g.lower),
        "hi": np.array(g.upper),
        "finger_neuron": ctl.finger_neuron.astype(np.int64),
        "q_init": ctl.q_init.copy(),
        "tips0": ctl.tips.copy(),
        "fst": fst,
        "fvec": fvec,
        "gst": gst,
        "phase": phase,
        "hold": hold,
        "scal": scal,
        "uu": uu,
        "vv": vv,
    }


def _run_fast(sc: Scenario, ctl: Controller) -> Episode:
    """Run the kinematic-plant loop compiled with numba (:func:`sim2d._fastloop.run`)."""
    from . import _fastloop

    dt = sc.control_period
    n_warm = int(round(sc.warmup / dt))
    K = int(round(sc.duration / dt))
    rec = _recorders(K, ctl.F)
    a = _compiled_args(sc, ctl)
    t0 = time.perf_counter()
    _fastloop.run(
        ctl.state.u.copy(), ctl.state.v.copy(), a["cpg_par"], a["W"], sc.physics_dt, sc.substeps, sc.k_s, sc.k_w,
        a["geo"], a["bases"], a["frames"], a["framesT"], a["lo"], a["hi"], a["finger_neuron"], a["q_init"],
        a["tips0"], n_warm, K, a["fst"], a["fvec"], a["gst"], a["phase"], a["hold"], a["scal"], a["uu"], a["vv"],
        rec["u"], rec["y"], rec["S"], rec["omega_cmd"], rec["omega"], rec["angle"], rec["q"], rec["phase"],
        rec["contact"], rec["tips"], rec["slip"],
    )  # fmt: skip
    el = time.perf_counter() - t0
    t_rec = dt * np.arange(K, dtype=float) + dt
    return Episode(
        sc,
        t_rec,
        wall_time={"controller": el, "plant": 0.0, "cpg": 0.0, "compiled loop": el},
        counts={},
        **rec,
    )


def _run_compiled_controller(sc: Scenario, ctl: Controller) -> Episode:
    """Run the closed loop with a physics plant: compiled controller and CPG ticks around its step."""
    from . import _fastloop

    plant = make_plant(sc)
    dt = sc.control_period
    n_warm = int(round(sc.warmup / dt))
    K = int(round(sc.duration / dt))
    rec = _recorders(K, ctl.F)
    a = _compiled_args(sc, ctl)
    names = ("fst", "fvec", "gst", "phase", "hold", "scal", "uu", "vv")
    fst, fvec, gst, phase, hold, scal, uu, vv = (a[k] for k in names)
    tips = fst[1]
    Sbuf = np.zeros((1, 2, 1))
    Wb = np.ascontiguousarray(a["W"][:, :, None])
    control_tick, cpg_tick = _fastloop.control_tick, _fastloop.cpg_tick
    geometry = ("geo", "bases", "frames", "framesT", "lo", "hi", "finger_neuron", "q_init")
    consts = (sc.k_s, sc.k_w, *(a[k] for k in geometry))
    cpg_consts = (a["cpg_par"], Wb, sc.physics_dt, sc.substeps, dt)
    recs = (rec["u"], rec["y"], rec["S"], rec["omega_cmd"], rec["q"], rec["phase"], rec["tips"])
    r_omega, r_angle, r_contact = rec["omega"], rec["angle"], rec["contact"]
    r_fn, r_ft, r_slip, r_ok = rec["normal_force"], rec["tangential_force"], rec["slip"], rec["gfo_ok"]
    t_ctl = t_plant = t_cpg = 0.0
    clock = time.perf_counter
    for n in range(n_warm + K):
        c0 = clock()
        control_tick(n * dt, fst, fvec, gst, phase, hold, scal, uu, *consts)
        c1 = clock()
        out = plant.step(tips, hold, float(scal[1]))
        c2 = clock()
        k = n - n_warm
        cpg_tick(k, fst, gst, phase, scal, uu, vv, Sbuf, *cpg_consts, *recs)
        c3 = clock()
        t_ctl += c1 - c0
        t_plant += c2 - c1
        t_cpg += c3 - c2
        if k >= 0:
            r_omega[k] = out.omega
            r_angle[k] = out.angle
            r_contact[k] = out.contact
            r_fn[k] = out.normal_force
            r_ft[k] = out.tangential_force
            r_slip[k] = out.slip
            r_ok[k] = out.gfo_ok
    t_rec = dt * np.arange(K, dtype=float) + dt
    return Episode(sc, t_rec, wall_time=_wall_time(plant, t_ctl, t_plant, t_cpg), counts=_counts(plant), **rec)


def _wall_time(plant: Any, t_ctl: float, t_plant: float, t_cpg: float) -> dict[str, float]:
    """Seconds per part; a plant with ``timing`` (pymunk) also splits off GFO and physics."""
    out = {"controller": t_ctl, "plant": t_plant, "cpg": t_cpg}
    out.update({k: float(v) for k, v in getattr(plant, "timing", {}).items()})
    return out


def _counts(plant: Any) -> dict[str, int]:
    """Event counts of a plant (``gfo_solves`` for pymunk)."""
    return {"gfo_solves": int(plant.gfo_solves)} if hasattr(plant, "gfo_solves") else {}


def run_episode(scenario: Scenario, fast: bool | None = None) -> Episode:
    """Simulate one episode (see module docstring).

    Parameters
    ----------
    scenario : Scenario
        What to simulate.
    fast : bool, optional
        Use the compiled controller of :mod:`sim2d._fastloop` (per-group feedback, numba
        installed): the whole closed loop in one kernel for the kinematic plant, per-tick
        kernels around ``plant.step`` for the pymunk plant. Default: whenever it applies.
        ``False`` runs the Python controller, the reference.
    """
    sc = scenario
    ctl = Controller(sc)
    applicable = sc.feedback == "group" and _have_numba()
    if fast and not applicable:
        from .errors import ScenarioError

        raise ScenarioError("fast", fast, "True only for feedback='group' with numba installed")
    if applicable and fast is not False:
        return _run_fast(sc, ctl) if sc.plant == "kinematic" else _run_compiled_controller(sc, ctl)
    plant = make_plant(sc)
    dt = sc.control_period
    n_warm = int(round(sc.warmup / dt))
    n_rec = int(round(sc.duration / dt))
    K = n_rec
    F = ctl.F
    rec = _recorders(K, F)
    t_ctl = t_plant = t_cpg = 0.0
    clock = time.perf_counter
    angle_cmd = 0.0  # the controller's object angle: Eq 12 integrated (Eq 11 follows it)
    prev_tips = ctl.tips.copy()
    for n in range(n_warm + n_rec):
        t = n * dt
        c0 = clock()
        ctl.triggers(t)
        ctl.plan(t, angle_cmd)
        S = ctl.feedback()
        w_cmd = ctl.omega_command()
        holding = ctl.holding()
        c1 = clock()
        out = plant.step(ctl.tips, holding, w_cmd)
        c2 = clock()
        ctl.advance_cpg()
        c3 = clock()
        t_ctl += c1 - c0
        t_plant += c2 - c1
        t_cpg += c3 - c2
        # slip of a holding finger: tip speed against the surface speed at its contact point
        if out.contact.any():
            v_tip = (ctl.tips - prev_tips) / dt
            r = ctl.tips.copy()
            r[:, 2] = 0.0
            v_surf = out.omega * np.stack([-r[:, 1], r[:, 0], np.zeros(F)], axis=1)
            slip = np.where(out.contact, np.linalg.norm(v_tip - v_surf, axis=1), 0.0)
        else:
            slip = np.zeros(F)
        if sc.plant == "kinematic":
            out.slip[:] = slip
        prev_tips[:] = ctl.tips
        if holding.any():
            angle_cmd += w_cmd * dt
        k = n - n_warm
        if k >= 0:
            rec["u"][k] = ctl.state.u
            rec["y"][k] = ctl.y
            rec["S"][k] = S
            rec["omega_cmd"][k] = w_cmd
            rec["omega"][k] = out.omega
            rec["angle"][k] = out.angle
            rec["q"][k] = ctl.q
            rec["phase"][k] = ctl.phase
            rec["contact"][k] = out.contact
            rec["tips"][k] = ctl.tips
            rec["normal_force"][k] = out.normal_force
            rec["tangential_force"][k] = out.tangential_force
            rec["slip"][k] = out.slip
            rec["gfo_ok"][k] = out.gfo_ok
    t_rec = dt * np.arange(K, dtype=float) + dt
    return Episode(sc, t_rec, wall_time=_wall_time(plant, t_ctl, t_plant, t_cpg), counts=_counts(plant), **rec)
