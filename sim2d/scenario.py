"""Scenario: everything one episode of the rotation sandbox needs, as one frozen dataclass.

Loadable from TOML (``Scenario.from_toml``); the toolkit's calibrated default lives in
``sim2d/data/default_scenario.toml`` (:func:`default_scenario`). SI units inside; the TOML may
give ``diameter_mm`` instead of ``diameter`` (the only millimetre field, at the config edge).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from importlib.resources import files
from pathlib import Path
from typing import Any

from cpg import MatsuokaParams
from graspopt.errors import GraspOptError
from graspopt.hand import DEFAULT_GEOMETRY, HandGeometry, can_grasp, graspable_diameters

from .disturbance import DISTURBANCE_KINDS, Disturbance
from .errors import ScenarioError, ScenarioFileError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = [
    "DIAMETER_RANGE",
    "MAX_PHYSICS_DT",
    "MAX_PHYSICS_STEPS",
    "MAX_RECORDED_TICKS",
    "MAX_SUBSTEPS",
    "MAX_WARMUP_TICKS",
    "MASS_RANGE",
    "MIN_RECORDED_TICKS",
    "OBJECT_HEIGHT_RANGE",
    "PLANAR_PLANTS",
    "REFLEXES",
    "Scenario",
    "TIP_RADIUS_RANGE",
    "default_scenario",
]

_FEEDBACK = ("group", "role")
#: most recorded control ticks of one episode (about 0.4 kB each, allocated up front: 4 GB)
MAX_RECORDED_TICKS = 1e7
#: most warm-up ticks (not recorded; bounded so that a typo does not run for days)
MAX_WARMUP_TICKS = 1e9
#: most physics (and CPG) steps per control tick, ``control_period / physics_dt``. The calibrated
#: default takes 10 (1 ms steps in a 10 ms tick), and its figures hardly move when the step is
#: 10 or 100 times finer, so 1000 leaves room for convergence studies; more only multiplies the
#: work of every tick (``physics_dt = 1e-9`` would be ten million steps per tick: about half a
#: minute of kinematic loop per simulated second).
MAX_SUBSTEPS = 1000
#: largest physics (and CPG) step [s]
MAX_PHYSICS_DT = 0.01
#: most physics (and CPG) steps of one episode, ``(warmup + duration) / physics_dt``. 1e8 is 160
#: times the longest episode the toolkit runs (experiments/bench_sweep.py: 620 s at 1 ms) and,
#: at the default 1 ms step, the same 1e5 s ceiling as ``MAX_RECORDED_TICKS``; it bounds an
#: episode to about a minute of the compiled kinematic loop or half an hour of the pymunk plant.
MAX_PHYSICS_STEPS = 100_000_000
#: fewest recorded control ticks (``duration / control_period``): the metrics need two samples
MIN_RECORDED_TICKS = 2
#: diameters a scenario may have at all [m] (which of them a hand can grasp is narrower)
DIAMETER_RANGE = (0.005, 0.2)
_PLANTS = ("kinematic", "pymunk", "mujoco")
#: plants that simulate a plane (the object turns on a vertical shaft; no gravity along z)
PLANAR_PLANTS = ("kinematic", "pymunk")
_JOINT_ANGLES = ("commanded", "measured")
_MOUNTS = ("auto", "free", "hinge")
#: object masses a scenario may have [kg] (MuJoCo's contacts at 1 ms are unstable below a few grams;
#: far beyond the hand's 10 N squeeze the object is dropped, which is what a user tests up there)
MASS_RANGE = (0.005, 1000.0)
#: fingertip radii a scenario may have [m] (a sphere on the mujoco plant, a disk on pymunk)
TIP_RADIUS_RANGE = (0.0005, 0.02)
#: object heights a scenario may have [m]
OBJECT_HEIGHT_RANGE = (0.005, 1.0)
#: the reflexes and responses of the control tick (docs/paper_readings.md §5c), in canonical order
REFLEXES = ("slip", "contact")


def _num(name: str, v: Any, low: float | None = None, high: float | None = None, strict: bool = False) -> float:
    if isinstance(v, bool):
        raise ScenarioError(name, v, "a real number")
    try:
        x = float(v)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(name, v, "a real number") from None
    rng = f"{'>' if strict else '>='} {low}" if low is not None else "finite"
    if high is not None:
        rng += f" and <= {high}"
    if (
        not math.isfinite(x)
        or (low is not None and (x <= low if strict else x < low))
        or (high is not None and x > high)
    ):
        raise ScenarioError(name, v, rng)
    return x


def _nested(table: str, value: Any, exc: Exception) -> ScenarioError:
    """Turn a sub-table's error into a ScenarioError naming ``table.field``."""
    if hasattr(exc, "field") and hasattr(exc, "allowed"):
        return ScenarioError(f"{table}.{exc.field}", getattr(exc, "value", None), str(exc.allowed))
    return ScenarioError(table, value, str(exc))


def _count(name: str, v: Any, low: int, high: int) -> int:
    """Check an integer count in ``[low, high]`` (an integral float such as 3.0 is accepted)."""
    if isinstance(v, bool) or (isinstance(v, float) and not (math.isfinite(v) and v.is_integer())):
        raise ScenarioError(name, v, f"an integer from {low} to {high}")
    try:
        import operator

        n = operator.index(int(v) if isinstance(v, float) else v)
    except TypeError:
        raise ScenarioError(name, v, f"an integer from {low} to {high}") from None
    if not low <= n <= high:
        raise ScenarioError(name, v, f"an integer from {low} to {high}")
    return int(n)


def _reflexes(v: Any) -> tuple[str, ...]:
    """Check the reflexes: names from :data:`REFLEXES` (a tuple, a list or ``"slip,contact"``), each once."""
    items = [p.strip() for p in v.replace("+", ",").split(",") if p.strip()] if isinstance(v, str) else v
    try:
        names = list(items)
    except TypeError:
        raise ScenarioError("reflexes", v, f"a list drawn from {REFLEXES}") from None
    for n in names:
        if n not in REFLEXES:
            raise ScenarioError("reflexes", v, f"a list drawn from {REFLEXES}")
    if len(set(names)) != len(names):
        raise ScenarioError("reflexes", v, "each reflex once")
    return tuple(r for r in REFLEXES if r in names)  # canonical order: one scenario, one digest


def _disturbances(v: Any, sc: Any) -> tuple[Disturbance, ...]:
    """Check the disturbances: :class:`Disturbance` objects, mappings or ``;``-joined spec strings."""
    if isinstance(v, str):
        v = [p for p in (q.strip() for q in v.split(";")) if p]
    try:
        items = list(v)
    except TypeError:
        raise ScenarioError("disturbances", v, "a list of disturbances") from None
    out = []
    for d in items:
        if isinstance(d, str):
            d = Disturbance.parse(d)
        elif not isinstance(d, Disturbance):
            d = Disturbance.from_dict(d)
        if d.finger is not None and d.finger >= sc.hand.n_fingers:
            raise ScenarioError("disturbance.finger", d.finger, f"a finger index from 0 to {sc.hand.n_fingers - 1}")
        out.append(d)
    if out and sc.plant == "kinematic":
        raise ScenarioError("disturbances", [d.kind for d in out], "none on the kinematic plant (physics plants only)")
    if sc.plant != "mujoco" and any(d.kind == "mass_step" for d in out):
        raise ScenarioError("disturbance.kind", "mass_step", f"one of {DISTURBANCE_KINDS[:-1]} on the {sc.plant} plant")
    return tuple(sorted(out, key=lambda d: (d.t, DISTURBANCE_KINDS.index(d.kind))))


def _seed(v: Any) -> int:
    """Check a seed: a non-negative integer (an integral float such as 3.0 is accepted)."""
    if isinstance(v, bool):
        raise ScenarioError("seed", v, "an integer >= 0")
    if isinstance(v, float):
        if not (math.isfinite(v) and v.is_integer()):
            raise ScenarioError("seed", v, "an integer >= 0")
        v = int(v)
    try:
        import operator

        seed = operator.index(v)
    except TypeError:
        raise ScenarioError("seed", v, "an integer >= 0") from None
    if not 0 <= seed < 2**63:
        raise ScenarioError("seed", v, "an integer >= 0 and < 2**63")
    return int(seed)


@dataclass(frozen=True)
class Scenario:
    """One episode of the planar disk-rotation sandbox.

    Parameters
    ----------
    diameter : float
        Object diameter [m] (the paper: 0.050 and 0.075).
    mass : float
        Object mass [kg], within ``MASS_RANGE`` (physics plants; on the mujoco plant with a free
        object, its weight ``mass * 9.81`` N is carried by the fingers).
    bearing_friction : float
        Viscous friction of the object's pivot [N m s/rad] (pymunk plant).
    load_torque : float
        Constant torque resisting the rotation [N m] (pymunk plant and the GFO).
    mu, mu_t : float
        Fingertip friction coefficient [-] and torsional friction [m] (> 0 on the mujoco plant).
    hand : HandGeometry
        Hand dimensions and joint limits.
    cpg : MatsuokaParams
        Neuron constants (Table I by default).
    inhibition : float
        Magnitude of the mutual inhibition (the signed weights are negative).
    k_s : float
        Feedback gain of Eqs 6-7 [1/rad].
    k_w : float
        Eq 12 gain [rad/s per unit of neuron output].
    feedback : {"group", "role"}
        Reading of Eqs 6-7 (docs/paper_readings.md §2; "group" is the default).
    approach_distance : float
        Radial stand-off of a free fingertip from the surface [m].
    approach_speed, release_speed : float
        Radial tip speeds of the approach and release moves [m/s].
    back_speed : float
        Largest joint speed of the back motion to the initial posture [rad/s].
    physics_dt : float
        Plant step [s]; also the CPG integration step. At most 0.01 s and at least
        ``control_period / MAX_SUBSTEPS``.
    control_period : float
        Controller tick [s], a multiple of ``physics_dt``.
    duration : float
        Recorded time [s]: at least ``MIN_RECORDED_TICKS`` control periods, at most
        ``MAX_RECORDED_TICKS``.
    warmup : float
        Closed-loop time simulated before recording [s] (skips the start-up transient). The
        whole episode takes at most ``MAX_PHYSICS_STEPS`` physics steps of ``physics_dt``.
    plant : {"kinematic", "pymunk", "mujoco"}
        Which plant: the kinematic reference, the planar pymunk sandbox or the 3-D MuJoCo hand
        (extra ``mujoco``).
    object_height : float
        Height of the cylinder [m] (mujoco plant; the grasp plane is its mid-height).
    object_mount : {"auto", "free", "hinge"}
        How the object is held apart from the fingers: ``"free"`` (a free body under gravity,
        held by the fingers alone; mujoco only), ``"hinge"`` (on a vertical shaft through its
        axis, as in the planar plants) or ``"auto"`` (free on the mujoco plant, hinge on the
        others). :attr:`mount` is the resolved value.
    tip_radius : float
        Fingertip radius [m]: the sphere of the mujoco plant's fingertips, the disk of the
        pymunk plant's (the kinematic plant's tips are points).
    seed : int
        Seed (initial CPG state perturbation; determinism).
    joint_angles : {"commanded", "measured"}
        Joint angles the feedback (Eqs 4-7) reads: the controller's commanded ones, or those
        the IK gives for the plant's actual fingertip positions (as encoders on a real hand
        would report; equal to the commanded ones for the kinematic plant).
    disturbances : tuple of Disturbance
        What happens to the hand during the episode (physics plants; docs/paper_readings.md §5c).
    reflexes : tuple of {"slip", "contact"}
        The slip reflex (on the grip) and the contact response (on the CPG's phase); ``()`` is
        the paper's controller. Their constants (docs/paper_readings.md §5c has the equations):
        ``slip_use`` (friction use that triggers the slip reflex, in (0, 1]) and ``slip_safe``
        (the fraction of ``slip_use`` under which its raise may decay, in (0, 1]), ``slip_speed`` [m/s],
        ``slip_gain`` and ``slip_max`` (grip factor raise per triggering tick and its largest
        value), ``slip_decay`` [s], ``settle_ticks`` (ticks a finger touches before the reflex reads
        it), ``friction_memory`` [s] (how long the friction sensed in a slide is remembered),
        ``contact_ticks`` (ticks without contact before the CPG is held) and ``rescue_speed``
        [m/s] (the corrective approach).
    """

    diameter: float = 0.050
    mass: float = 0.1
    bearing_friction: float = 1e-4
    load_torque: float = 0.0
    mu: float = 0.8
    mu_t: float = 0.003
    hand: HandGeometry = field(default_factory=lambda: DEFAULT_GEOMETRY)
    cpg: MatsuokaParams = field(default_factory=MatsuokaParams)
    inhibition: float = 1.8
    k_s: float = 10.0
    k_w: float = 0.08
    feedback: str = "group"
    approach_distance: float = 0.005
    approach_speed: float = 0.02
    release_speed: float = 0.02
    back_speed: float = 0.5
    physics_dt: float = 1e-3
    control_period: float = 1e-2
    duration: float = 30.0
    warmup: float = 0.0
    plant: str = "kinematic"
    seed: int = 0
    joint_angles: str = "commanded"
    object_height: float = 0.1
    object_mount: str = "auto"
    tip_radius: float = 0.004
    disturbances: tuple[Disturbance, ...] = ()
    reflexes: tuple[str, ...] = ()
    slip_use: float = 0.95
    slip_speed: float = 0.01
    slip_gain: float = 3.0
    slip_max: float = 20.0
    slip_decay: float = 1.0
    slip_safe: float = 0.84
    settle_ticks: int = 10
    friction_memory: float = 10.0
    contact_ticks: int = 3
    rescue_speed: float = 0.5

    def __post_init__(self) -> None:
        s = object.__setattr__
        s(self, "diameter", _num("diameter", self.diameter, *DIAMETER_RANGE))
        s(self, "mass", _num("mass", self.mass, *MASS_RANGE))
        s(self, "bearing_friction", _num("bearing_friction", self.bearing_friction, 0.0))
        s(self, "load_torque", _num("load_torque", self.load_torque, 0.0))
        s(self, "mu", _num("mu", self.mu, 0.0))
        s(self, "mu_t", _num("mu_t", self.mu_t, 0.0))
        s(self, "inhibition", _num("inhibition", self.inhibition, 0.0))
        s(self, "k_s", _num("k_s", self.k_s, 0.0))
        s(self, "k_w", _num("k_w", self.k_w, 0.0))
        for name in (
            "approach_distance",
            "approach_speed",
            "release_speed",
            "back_speed",
            "physics_dt",
            "control_period",
            "duration",
        ):
            s(self, name, _num(name, getattr(self, name), 0.0, strict=True))
        s(self, "warmup", _num("warmup", self.warmup, 0.0))
        if self.feedback not in _FEEDBACK:
            raise ScenarioError("feedback", self.feedback, f"one of {_FEEDBACK}")
        if self.plant not in _PLANTS:
            raise ScenarioError("plant", self.plant, f"one of {_PLANTS}")
        s(self, "object_height", _num("object_height", self.object_height, *OBJECT_HEIGHT_RANGE))
        s(self, "tip_radius", _num("tip_radius", self.tip_radius, *TIP_RADIUS_RANGE))
        if self.object_mount not in _MOUNTS:
            raise ScenarioError("object_mount", self.object_mount, f"one of {_MOUNTS}")
        if self.plant == "mujoco":
            for name in ("mu", "mu_t"):  # MuJoCo's elliptic soft-finger cone needs both
                if getattr(self, name) <= 0:
                    raise ScenarioError(name, getattr(self, name), "> 0 on the mujoco plant (its soft-finger cone)")
        if self.object_mount == "free" and self.plant in PLANAR_PLANTS:
            raise ScenarioError(
                "object_mount",
                self.object_mount,
                f"'hinge' or 'auto' on the {self.plant} plant (a planar plant turns its object on a shaft; "
                "'free' needs plant = 'mujoco')",
            )
        s(self, "disturbances", _disturbances(self.disturbances, self))
        s(self, "reflexes", _reflexes(self.reflexes))
        s(self, "slip_use", _num("slip_use", self.slip_use, 0.0, 1.0, strict=True))
        s(self, "slip_speed", _num("slip_speed", self.slip_speed, 0.0, strict=True))
        s(self, "slip_gain", _num("slip_gain", self.slip_gain, 0.0))
        s(self, "slip_max", _num("slip_max", self.slip_max, 1.0))
        s(self, "slip_decay", _num("slip_decay", self.slip_decay, 0.0, strict=True))
        s(self, "slip_safe", _num("slip_safe", self.slip_safe, 0.0, 1.0, strict=True))
        s(self, "settle_ticks", _count("settle_ticks", self.settle_ticks, 1, 10_000))
        s(self, "friction_memory", _num("friction_memory", self.friction_memory, 0.0, strict=True))
        s(self, "contact_ticks", _count("contact_ticks", self.contact_ticks, 1, 10_000))
        s(self, "rescue_speed", _num("rescue_speed", self.rescue_speed, 0.0, 1.0, strict=True))
        if self.joint_angles not in _JOINT_ANGLES:
            raise ScenarioError("joint_angles", self.joint_angles, f"one of {_JOINT_ANGLES}")
        if not isinstance(self.hand, HandGeometry):
            raise ScenarioError("hand", self.hand, "a HandGeometry")
        if not isinstance(self.cpg, MatsuokaParams):
            raise ScenarioError("cpg", self.cpg, "a MatsuokaParams")
        if self.physics_dt > MAX_PHYSICS_DT:
            raise ScenarioError("physics_dt", self.physics_dt, f"<= {MAX_PHYSICS_DT} s")
        cp = self.control_period
        if cp > MAX_SUBSTEPS * MAX_PHYSICS_DT:  # no physics_dt could do: the tick is at fault
            raise ScenarioError(
                "control_period",
                cp,
                f"<= {MAX_SUBSTEPS * MAX_PHYSICS_DT:g} s (at most {MAX_SUBSTEPS} physics steps per control tick, "
                f"physics_dt <= {MAX_PHYSICS_DT} s)",
            )
        ratio = cp / self.physics_dt  # may be inf for a subnormal physics_dt: refused here, before round()
        if not ratio <= MAX_SUBSTEPS + 1e-6:
            raise ScenarioError(
                "physics_dt",
                self.physics_dt,
                f">= control_period / {MAX_SUBSTEPS} = {cp / MAX_SUBSTEPS:g} s "
                f"(at most {MAX_SUBSTEPS} physics steps per control tick of {cp:g} s)",
            )
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ScenarioError("control_period", cp, f"a whole multiple of physics_dt = {self.physics_dt}")
        s(self, "seed", _seed(self.seed))
        if self.duration / cp > MAX_RECORDED_TICKS:
            raise ScenarioError(
                "duration",
                self.duration,
                f"at most {MAX_RECORDED_TICKS:.0e} recorded ticks (duration / control_period)",
            )
        if self.duration / cp < MIN_RECORDED_TICKS - 1e-9:
            raise ScenarioError(
                "duration",
                self.duration,
                f">= {MIN_RECORDED_TICKS} control ticks = {MIN_RECORDED_TICKS * cp:g} s "
                f"(the metrics need {MIN_RECORDED_TICKS} recorded samples; control_period = {cp:g} s)",
            )
        if self.warmup / cp > MAX_WARMUP_TICKS:
            raise ScenarioError(
                "warmup", self.warmup, f"at most {MAX_WARMUP_TICKS:.0e} ticks (warmup / control_period)"
            )
        if self.physics_steps > MAX_PHYSICS_STEPS:
            name = "warmup" if self.warmup > self.duration else "duration"  # the larger part: what to cut
            raise ScenarioError(
                name,
                getattr(self, name),
                f"at most {MAX_PHYSICS_STEPS:.0e} physics steps per episode, (warmup + duration) / physics_dt: "
                f"here ({self.warmup:g} + {self.duration:g}) s / {self.physics_dt:g} s = {self.physics_steps:.6g}",
            )
        if not can_grasp(self.hand, self.diameter, self.approach_distance):
            rng = self.graspable_diameters()
            where = (
                f"{1e3 * rng[0]:.1f} to {1e3 * rng[1]:.1f} mm for this hand with its stand-off "
                f"approach_distance = {1e3 * self.approach_distance:.2f} mm"
                if rng
                else "none: this hand cannot grasp any cylinder from 5 to 200 mm with this stand-off"
            )
            raise ScenarioError(
                "diameter",
                self.diameter,
                f"a cylinder the hand can grasp (initial posture within the joint limits): {where}",
            )

    @property
    def radius(self) -> float:
        """Object radius [m]."""
        return 0.5 * self.diameter

    @property
    def mount(self) -> str:
        """Resolved ``object_mount``: ``"free"`` or ``"hinge"``."""
        if self.object_mount != "auto":
            return self.object_mount
        return "free" if self.plant == "mujoco" else "hinge"

    @property
    def substeps(self) -> int:
        """Physics (and CPG) steps per control tick."""
        return int(round(self.control_period / self.physics_dt))

    @property
    def recorded_ticks(self) -> int:
        """Control ticks recorded, ``duration / control_period`` rounded (what :func:`~sim2d.run_episode` records)."""
        return int(round(self.duration / self.control_period))

    @property
    def warmup_ticks(self) -> int:
        """Control ticks simulated before recording, ``warmup / control_period`` rounded."""
        return int(round(self.warmup / self.control_period))

    @property
    def physics_steps(self) -> int:
        """Physics (and CPG) steps of the whole episode: ``(warmup_ticks + recorded_ticks) * substeps``."""
        return (self.warmup_ticks + self.recorded_ticks) * self.substeps

    def graspable_diameters(self) -> tuple[float, float] | None:
        """Return the range ``(d_min, d_max)`` [m] of diameters this scenario accepts (``None``: none).

        Those of ``DIAMETER_RANGE`` (5 to 200 mm) that its hand can take up the initial grasp of
        with its stand-off ``approach_distance`` (:func:`graspopt.hand.can_grasp`), scanned at
        0.1 mm: the range a user gets, e.g. ``default_scenario().graspable_diameters()``. The
        hand alone (stand-off 0, ``graspopt.hand.graspable_diameters(hand)``) reaches further.
        """
        return graspable_diameters(self.hand, self.approach_distance, *DIAMETER_RANGE)

    def with_(self, **changes: Any) -> Scenario:
        """Copy with fields changed (``diameter_mm`` accepted); unknown fields raise :class:`ScenarioError`."""
        known = {f.name for f in fields(self)}
        for k, v in changes.items():
            if k not in known | {"diameter_mm"}:
                raise ScenarioError(k, v, f"one of the scenario fields {sorted(known | {'diameter_mm'})}")
        if "diameter_mm" in changes:
            if "diameter" in changes:
                raise ScenarioError("diameter_mm", changes["diameter_mm"], "either diameter or diameter_mm, not both")
            changes["diameter"] = _num("diameter_mm", changes.pop("diameter_mm"), 5.0, 200.0) / 1000.0
        return replace(self, **changes)

    # ------------------------------------------------------------------ TOML
    def to_dict(self) -> dict[str, Any]:
        """TOML-ready mapping (``[hand]`` and ``[cpg]`` sub-tables)."""
        d = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("hand", "cpg")}
        d["hand"] = self.hand.to_dict()
        d["cpg"] = asdict(self.cpg)
        d["disturbances"] = [x.to_dict() for x in self.disturbances]
        d["reflexes"] = list(self.reflexes)
        return d

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], base: Scenario | None = None) -> Scenario:
        """Build from a mapping (missing fields from ``base`` or the defaults)."""
        if not isinstance(data, Mapping):
            raise ScenarioError("scenario", data, "a table of scenario fields")
        known = {f.name for f in fields(cls)} | {"diameter_mm"}
        kw: dict[str, Any] = {}
        for k, v in data.items():
            if k not in known:
                raise ScenarioError(str(k), v, f"one of the scenario fields {sorted(known)}")
            kw[k] = v
        if "diameter_mm" in kw:
            if "diameter" in kw:
                raise ScenarioError("diameter_mm", kw["diameter_mm"], "either diameter or diameter_mm, not both")
            kw["diameter"] = _num("diameter_mm", kw.pop("diameter_mm"), 5.0, 200.0) / 1000.0
        start = base or cls()
        if "hand" in kw:
            if not isinstance(kw["hand"], Mapping):
                raise ScenarioError("hand", kw["hand"], "a table of hand dimensions ([hand] in TOML)")
            try:
                kw["hand"] = HandGeometry.from_dict({**start.hand.to_dict(), **dict(kw["hand"])})
            except (GraspOptError, TypeError, ValueError) as exc:
                raise _nested("hand", kw["hand"], exc) from None
        if "cpg" in kw:
            if not isinstance(kw["cpg"], Mapping):
                raise ScenarioError("cpg", kw["cpg"], "a table of neuron constants ([cpg] in TOML)")
            try:
                kw["cpg"] = MatsuokaParams.from_dict({**asdict(start.cpg), **dict(kw["cpg"])})
            except (TypeError, ValueError) as exc:
                raise _nested("cpg", kw["cpg"], exc) from None
        return replace(start, **kw)

    @classmethod
    def from_toml(cls, path: str | Path, base: Scenario | None = None) -> Scenario:
        """Load a TOML file (top-level keys are fields; ``[hand]`` and ``[cpg]`` tables)."""
        try:
            with open(path, "rb") as fh:
                data = tomllib.load(fh)
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
            raise ScenarioFileError(str(path), f"not a readable TOML file ({exc})") from None
        data.pop("calibration", None)  # provenance notes written by experiments/calibrate.py
        try:
            return cls.from_dict(data, base)
        except ScenarioError as exc:
            raise ScenarioError(f"{path}: {exc.field}", exc.value, exc.allowed) from None

    def digest(self) -> str:
        """Return a 16-hex-digit SHA-256 of every field (``to_dict`` as canonical JSON): equal iff the scenarios are."""
        import hashlib
        import json

        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_toml(self) -> str:
        """TOML text of the scenario."""
        import tomli_w

        return tomli_w.dumps(self.to_dict())


def default_scenario(**changes: Any) -> Scenario:
    """Return the calibrated default scenario shipped with the package, with optional changes.

    ``plant="mujoco"`` starts from the mujoco plant's own calibration
    (``sim2d/data/default_scenario_mujoco.toml``), which keeps the other changes (e.g.
    ``default_scenario(diameter=0.075, plant="mujoco")``); the other plants share the
    kinematic calibration (``sim2d/data/default_scenario.toml``).
    """
    name = "default_scenario_mujoco.toml" if changes.get("plant") == "mujoco" else "default_scenario.toml"
    path = files("sim2d").joinpath(f"data/{name}")
    base = Scenario.from_toml(str(path)) if path.is_file() else Scenario()
    return base.with_(**changes) if changes else base
