"""Disturbances, the slip reflex and the contact response (issue N)."""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sim2d
from sim2d import Scenario, ScenarioError, default_scenario
from sim2d.controller import Controller
from sim2d.disturbance import Disturbance, Schedule
from sim2d.plants import TickInput

ROOT = Path(__file__).resolve().parents[2]
#: the last commit before the reflexes and disturbances entered the control tick
BEFORE = "3362c39"


def _away(sc: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """Contact-point targets 10 mm off the surface (nobody touches) and no holding finger."""
    tips = _surface_tips(sc, off=0.01)
    return tips, np.zeros(len(tips), bool)


@pytest.mark.parametrize("plant", ["pymunk", "mujoco"])
def test_an_impulse_changes_the_angular_momentum_by_its_magnitude(plant: str) -> None:
    pytest.importorskip(plant)
    J = 2e-5  # N m s
    sc = default_scenario(
        plant=plant, object_mount="hinge", bearing_friction=0.0, disturbances=f"torque_impulse:t=0.05,magnitude={J}"
    )
    from sim2d.plants import make_plant

    p = make_plant(sc)
    tips, hold = _away(sc)
    w = []
    for _ in range(8):
        w.append(p.step(tips, hold, 0.0).omega)
    inertia = 0.5 * sc.mass * sc.radius**2  # the cylinder about its axis
    assert w[4] == pytest.approx(0.0, abs=1e-12) and w[6] == pytest.approx(J / inertia, rel=1e-3)


def _surface_tips(sc: Scenario, off: float = 0.0) -> np.ndarray:
    """Contact points (F, 3) [m] ``off`` outside the object's surface at the fingers' base angles."""
    ang = np.array(sc.hand.base_angles)
    r = sc.radius + off
    return np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros(ang.size)], 1)


def test_a_friction_drop_shows_in_the_contact_forces_cone() -> None:
    pytest.importorskip("mujoco")
    from sim2d.plants.mujoco_ import MujocoPlant

    sc = default_scenario(plant="mujoco", disturbances="friction_drop:t=2.0,magnitude=0.3")
    p = MujocoPlant(sc)
    tips = _surface_tips(sc)
    use = []
    for n in range(300):
        hold = np.ones(4, bool) if n < 100 else np.array([True, False, True, False])
        t = tips.copy()
        if n >= 100:
            t[[1, 3]] *= 1.3
        o = p.step(t, hold, 0.0)
        use.append(o.tangential_norm[0] / o.normal_force[0] if o.normal_force[0] > 0.1 else np.nan)
    assert np.allclose(p.model.pair_friction[:, :2], 0.3)
    assert np.nanmin(use[150:199]) > 0.45  # held by two fingers at mu = 0.8: about 0.6 of f_n
    after = np.array(use[201:210])  # while it slides down (0.14 s later the tips reach its rim)
    after = after[np.isfinite(after)]
    # afterwards on or inside the new cone (MuJoCo's soft contacts: to a percent)
    assert after.size == 9 and after.max() <= 0.3 * 1.01 and after.min() > 0.25


def _one_group_holds(reflexes: str = "slip", **changes: object):
    """A controller whose group 0 holds in ROTATE (group 1 free); contact, f_n, slip and |f_t| to fill in."""
    sc = default_scenario(reflexes=reflexes, **changes)
    ctl = Controller(sc)
    st, F = ctl.state, ctl.n_fingers
    st.phase[:] = [2, 0]
    st.hold[:] = ctl.hand.finger_neuron == 0
    contact, fn, slip, ft = np.ones(F, bool), np.ones(F), np.zeros(F), np.zeros(F)
    return sc, ctl, TickInput(0.0, 0.0, contact, fn, ft, slip, True, st.tips, ft)


def test_the_slip_reflex_raises_the_grip_in_the_tick_it_senses_slip() -> None:
    sc, ctl, out = _one_group_holds()
    st, ft = ctl.state, out.tangential_norm
    ft[0] = 0.99 * sc.mu * out.normal_force[0]  # friction use 0.99 > slip_use 0.95 ...
    for _ in range(sc.settle_ticks - 1):  # ... but the finger is still settling on the surface
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.grip[0] == 1.0
    ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.grip[0] == 1.0 + sc.slip_gain  # raised in this very tick
    ft[0] = 0.5 * (sc.slip_safe + 1.0) * sc.slip_use * sc.mu * out.normal_force[0]  # under the trigger, not safe: kept
    ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.grip[0] == 1.0 + sc.slip_gain
    ft[0] = 0.0
    ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert 1.0 < st.grip[0] < 1.0 + sc.slip_gain  # and it decays once safe
    assert st.grip[0] == pytest.approx(1.0 + sc.slip_gain * math.exp(-sc.control_period / sc.slip_decay))
    assert st.mu_seen[0] == pytest.approx(sc.mu)  # nothing slid: the friction is what was assumed


def test_at_a_hand_over_friction_use_does_not_trigger_but_a_slide_does() -> None:
    sc, ctl, out = _one_group_holds()
    st, ft, slip = ctl.state, out.tangential_norm, out.slip
    st.phase[:] = [2, 2]  # both groups hold, every finger touching: the GFO plans the outgoing pair to the cone
    st.hold[:] = True
    for _ in range(sc.settle_ticks):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    ft[0] = 0.99 * sc.mu * out.normal_force[0]
    ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.grip[0] == 1.0
    slip[0] = 2.0 * sc.slip_speed
    ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.grip[0] == 1.0 + sc.slip_gain


def test_a_finger_that_keeps_sliding_tells_the_friction_and_the_grip_keeps_up_with_it() -> None:
    sc, ctl, out = _one_group_holds(friction_memory=5.0)
    st, ft, slip, fn = ctl.state, out.tangential_norm, out.slip, out.normal_force
    for _ in range(sc.settle_ticks):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    ft[0], slip[0] = 0.2 * fn[0], 2.0 * sc.slip_speed  # sliding under |f_t| = 0.2 f_n: the friction is 0.2
    for _ in range(2):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.mu_seen[0] == pytest.approx(sc.mu)  # two ticks may be a hand-over's jolt
    ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    keep = math.exp(-sc.control_period / 5.0)
    assert st.mu_seen[0] == pytest.approx(sc.mu + (0.2 - sc.mu) * keep)
    ft[0], slip[0] = 0.0, 0.0  # held again: the raise decays, but not under mu / mu_seen
    for _ in range(500):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
        assert st.grip[0] >= sc.mu / st.mu_seen[0] - 1e-12
    assert 1.0 < st.grip[0] < sc.mu / 0.2  # the friction estimate relaxes back over friction_memory
    assert st.mu_seen[0] == pytest.approx(sc.mu + (0.2 - sc.mu) * keep**501)


def test_only_an_unbroken_slide_of_three_ticks_tells_the_friction() -> None:
    sc, ctl, out = _one_group_holds()
    st, ft, slip, fn = ctl.state, out.tangential_norm, out.slip, out.normal_force
    for _ in range(sc.settle_ticks):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    ft[0] = 0.2 * fn[0]
    for sliding in (True, True, False, True, True):  # two jolts, not one slide
        slip[0] = 2.0 * sc.slip_speed if sliding else 0.0
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.mu_seen[0] == sc.mu


def test_what_the_friction_estimate_does_not_read() -> None:
    sc, ctl, out = _one_group_holds()
    st, ft, slip, fn = ctl.state, out.tangential_norm, out.slip, out.normal_force
    for _ in range(sc.settle_ticks):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    slip[0] = 2.0 * sc.slip_speed
    ft[0] = np.nan  # a plant that does not measure |f_t|: the slide triggers, the friction stays
    for _ in range(4):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.mu_seen[0] == sc.mu and st.grip[0] == 1.0 + 4 * sc.slip_gain
    ft[0], fn[0] = 0.1, 0.0  # no normal force: nothing to divide by
    for _ in range(4):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.mu_seen[0] == sc.mu
    ft[0], fn[0] = 0.0, 1.0  # sliding with no tangential force at all: the estimate stops at 1 % of mu
    for _ in range(3):
        ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.mu_seen[0] == pytest.approx(sc.mu + (0.01 * sc.mu - sc.mu) * ctl.settings.friction_keep)


def test_a_frictionless_hand_has_no_friction_to_use_and_no_floor() -> None:
    sc, ctl, out = _one_group_holds(mu=0.0)
    st, ft = ctl.state, out.tangential_norm
    ft[0] = 0.5
    with np.errstate(all="raise"):
        for _ in range(sc.settle_ticks + 5):
            ctl.tick.reflexes(st, ctl.hand, ctl.settings, out)
    assert st.grip[0] == 1.0 and st.mu_seen[0] == 0.0


def test_slip_safe_is_a_fraction_of_slip_use_so_any_slip_use_is_accepted() -> None:
    sc = default_scenario(reflexes="slip", slip_use=0.5)
    assert sc.slip_safe == 0.84 and Controller(sc).settings.slip_safe == pytest.approx(0.42)


def test_the_grip_raises_the_measured_normal_force_within_one_tick() -> None:
    pytest.importorskip("mujoco")
    from sim2d.plants.mujoco_ import MujocoPlant

    sc = default_scenario(plant="mujoco")
    p = MujocoPlant(sc)
    tips = _surface_tips(sc)
    hold = np.ones(4, bool)
    for _ in range(100):
        before = p.step(tips, hold, 0.0).normal_force.copy()
    after = p.step(tips, hold, 0.0, grip=2.0).normal_force
    assert np.all(after > 1.8 * before)


def _sensed(contact: np.ndarray, tips: np.ndarray) -> sim2d.plants.PlantOutput:
    """A plant output with these contact flags (1 N normal forces, no tangential force, no slip)."""
    F = contact.size
    z = np.zeros(F)
    return sim2d.plants.PlantOutput(0.0, 0.0, contact.copy(), np.ones(F), z, z, True, tips.copy(), tangential_norm=z)


def _alone(sc: Scenario) -> tuple[Controller, Any]:
    """A controller run (every commanded contact made) until group 1 holds alone and its fingers settle."""
    ctl = Controller(sc)
    st = ctl.state
    n = [0]

    def tick(contact: np.ndarray | None = None) -> np.ndarray:
        tips, hold, _ = ctl.control(n[0] * sc.control_period)
        ctl.advance(_sensed(hold if contact is None else contact, tips))
        n[0] += 1
        return hold.copy()

    while not (st.phase[0] == 2 and st.phase[1] != 2):
        tick()
    for _ in range(10):
        hold = tick()
    return ctl, (tick, hold)


@pytest.mark.parametrize("reflexes", ["contact", "slip"])
def test_a_lost_finger_brings_the_other_group_at_the_rescue_speed(reflexes: str) -> None:
    """Corrective approach: group 1's settled finger loses contact -> group 2 approaches at ``rescue_speed``."""
    sc = default_scenario(reflexes=reflexes, rescue_speed=0.4)
    ctl, (tick, hold) = _alone(sc)
    st = ctl.state
    assert st.phase[1] in (0, 3, 4)  # FREE, RELEASE or BACK: not on the object
    lost = hold.copy()
    lost[0] = False
    tick(lost)  # the tick that senses the loss
    tick(lost)  # the next tick starts group 2's approach (from where its tips are)
    if reflexes == "slip":  # without the contact response nothing happens to group 2
        assert st.phase[1] != 1
        return
    assert st.phase[1] == 1 and st.rescue[1] == 2
    ang = st.contact_angle[1]  # finger 2's straight line onto the surface
    goal = np.array([sc.radius * np.cos(ang), sc.radius * np.sin(ang), sc.hand.grasp_height])
    dist = float(np.linalg.norm(goal - st.start_tips[1]))
    fast = math.ceil(dist / (0.4 * sc.control_period))  # ticks at the rescue speed
    assert dist / (sc.approach_speed * sc.control_period) > 4 * (fast + 1)  # the CPG's approach: far slower
    n = 0
    while st.phase[1] == 1 and n < 100:
        tick(lost)
        n += 1
    assert n <= fast + 1
    assert st.phase[1] == 2 and st.rescue[1] == 0  # on the object and holding; the rescue is over


def test_the_contact_response_holds_the_cpg_until_contact_returns() -> None:
    sc = default_scenario(reflexes="contact")
    ctl = Controller(sc)
    st = ctl.state
    n = 0

    def tick(contact: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        nonlocal n
        tips, hold, w = ctl.control(n * sc.control_period)
        ctl.advance(_sensed(hold if contact is None else contact, tips))
        n += 1
        return hold.copy(), w

    while not (st.phase[0] == 2 and st.phase[1] != 2):  # every commanded contact made, until group 1 holds alone
        hold, _ = tick()
    for _ in range(10):  # its fingers settle
        hold, _ = tick()
    u0 = st.u.copy()
    lost = hold.copy()
    lost[0] = False  # finger 1 loses contact for 3 s
    phases = []
    for _ in range(300):
        _, w = tick(lost)
        phases.append(st.phase.copy())
    # no trigger while held: group 1 keeps holding (no release); group 2 gets no contact command
    # from the CPG, but the corrective approach brings it onto the object, where it stays
    ph = np.array(phases)
    assert st.paused[0] and (ph[:, 0] == 2).all()
    held = np.flatnonzero(ph[:, 1] == 2)
    assert held.size and (ph[held[0] :, 1] == 2).all()
    assert w == 0.0  # Eq 12 is held too
    frozen = st.u.copy()
    assert np.abs(frozen - u0).max() < 0.5  # held near where contact was lost (3 s of CPG would move it far more)
    for _ in range(5):  # contact again: the CPG goes on
        tick()
    assert not st.paused[0] and not np.array_equal(st.u, frozen)


_BITS = textwrap.dedent(
    """
    import hashlib, sim2d
    h = hashlib.sha256()
    for plant in ("kinematic", "pymunk"):
        sc = sim2d.default_scenario(plant=plant, load_torque=0.002, warmup=2.0, duration=12.0)
        ep = sim2d.run_episode(sc, fast=False)
        for a in (ep.u, ep.angle, ep.q, ep.normal_force, ep.slip):
            h.update(a.tobytes())
    print(h.hexdigest())
    """
)


def test_no_reflexes_give_the_bits_of_the_controller_before_them(tmp_path: Path) -> None:
    """``reflexes = ()`` (the default) is the paper's controller: the same bits as the code before them."""
    pytest.importorskip("pymunk")
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", BEFORE], capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:  # pragma: no cover - a tree without history
        pytest.skip(f"no git history to compare with ({exc})")
    old = tmp_path / "old"
    old.mkdir()
    subprocess.run(["tar", "-x", "-C", str(old)], input=archive, check=True)
    digests = []
    for tree in (old, ROOT):
        env = {**os.environ, "PYTHONPATH": str(tree)}
        run = subprocess.run([sys.executable, "-c", _BITS], capture_output=True, text=True, env=env, cwd=tmp_path)
        assert run.returncode == 0, run.stderr[-800:]
        digests.append(run.stdout.strip())
    assert digests[0] == digests[1] and len(digests[0]) == 64
    assert digests[0] != hashlib.sha256(b"").hexdigest()


@pytest.mark.parametrize(
    ("changes", "field"),
    [
        ({"disturbances": "wobble:t=1"}, "disturbance.kind"),
        ({"disturbances": "torque_impulse:t=-1,magnitude=1e-4"}, "disturbance.t"),
        ({"disturbances": "torque_impulse:t=nan,magnitude=1e-4"}, "disturbance.t"),
        ({"disturbances": "load_step:t=1,magnitude=-0.1"}, "disturbance.magnitude"),
        ({"disturbances": "friction_drop:t=1,magnitude=inf"}, "disturbance.magnitude"),
        ({"disturbances": "push_off:t=1,duration=0.5"}, "disturbance.finger"),
        ({"disturbances": "push_off:t=1,finger=7,duration=0.5"}, "disturbance.finger"),
        ({"disturbances": "finger_block:t=1,finger=1,duration=0"}, "disturbance.duration"),
        ({"disturbances": "load_step:t=1,magnitude=0.1,finger=1"}, "disturbance.finger"),
        ({"disturbances": "load_step:t=1,magnitude=0.1,speed=3"}, "--disturb"),
        ({"disturbances": "mass_step:t=1,magnitude=2"}, "disturbance.kind"),  # pymunk has no mass step
        ({"disturbances": [{"kind": "load_step", "t": 1, "colour": "red"}]}, "disturbance.colour"),
        ({"disturbances": 5}, "disturbances"),
        ({"reflexes": "slip,sneeze"}, "reflexes"),
        ({"reflexes": ("slip", "slip")}, "reflexes"),
        ({"slip_use": 0.0}, "slip_use"),
        ({"slip_use": 1.5}, "slip_use"),
        ({"slip_speed": 0.0}, "slip_speed"),
        ({"slip_gain": -1.0}, "slip_gain"),
        ({"slip_max": 0.5}, "slip_max"),
        ({"slip_decay": 0.0}, "slip_decay"),
        ({"slip_safe": 0.0}, "slip_safe"),
        ({"slip_safe": 1.5}, "slip_safe"),
        ({"settle_ticks": 0}, "settle_ticks"),
        ({"settle_ticks": 1.5}, "settle_ticks"),
        ({"friction_memory": 0.0}, "friction_memory"),
        ({"friction_memory": "long"}, "friction_memory"),
        ({"contact_ticks": 0}, "contact_ticks"),
        ({"contact_ticks": 2.5}, "contact_ticks"),
        ({"rescue_speed": 0.0}, "rescue_speed"),
        ({"rescue_speed": 1.5}, "rescue_speed"),
        ({"rescue_speed": "fast"}, "rescue_speed"),
    ],
)
def test_bad_disturbances_and_reflexes_are_refused_naming_the_field(changes: dict, field: str) -> None:
    with pytest.raises(ScenarioError) as info:
        default_scenario(plant="pymunk").with_(**changes)
    assert info.value.field == field


def test_the_kinematic_plant_refuses_disturbances() -> None:
    with pytest.raises(ScenarioError, match="disturbances"):
        default_scenario(disturbances="torque_impulse:t=1,magnitude=1e-4")


def test_disturbances_and_reflexes_round_trip_through_toml(tmp_path: Path) -> None:
    sc = default_scenario(
        plant="mujoco",
        disturbances=(Disturbance("push_off", 30.0, finger=1, duration=0.5), Disturbance("mass_step", 25.0, 2.0)),
        reflexes=("contact", "slip"),
    )
    assert sc.reflexes == ("slip", "contact") and [d.kind for d in sc.disturbances] == ["mass_step", "push_off"]
    path = tmp_path / "s.toml"
    path.write_text(sc.to_toml())
    assert Scenario.from_toml(path) == sc and Scenario.from_toml(path).digest() == sc.digest()
    tables = tmp_path / "t.toml"  # the [[disturbances]] tables a user writes
    tables.write_text(
        'plant = "mujoco"\nreflexes = ["slip", "contact"]\n'
        '[[disturbances]]\nkind = "mass_step"\nt = 25.0\nmagnitude = 2.0\n'
        '[[disturbances]]\nkind = "push_off"\nt = 30.0\nfinger = 1\nduration = 0.5\n'
    )
    assert Scenario.from_toml(tables, default_scenario(plant="mujoco")) == sc


def test_the_schedule_reads_each_kind_in_its_tick() -> None:
    ds = [
        Disturbance("torque_impulse", 0.015, 1e-4),
        Disturbance("load_step", 0.02, 0.01),
        Disturbance("push_off", 0.01, finger=2, duration=0.025),
    ]
    s = Schedule(ds, 4, 0.01)
    ticks = [s.advance() for _ in range(5)]
    assert [t.impulse for t in (s,)] == [0.0]
    s = Schedule(ds, 4, 0.01)
    got = [(t.impulse, t.extra_load, t.pushed[2], t.changed) for t in (s.advance() for _ in range(5))]
    assert got == [(0.0, 0.0, False, False), (1e-4, 0.0, True, False), (0.0, 0.01, True, True),
                   (0.0, 0.01, True, False), (0.0, 0.01, False, False)]  # fmt: skip
    assert len(ticks) == 5


def test_cli_takes_disturbances_and_reflexes_and_refuses_bad_ones(capsys: pytest.CaptureFixture[str]) -> None:
    import sim2d.__main__ as cli

    argv = ["run", "--plant", "pymunk", "--duration", "2", "--disturb", "load_step:t=1,magnitude=0.001"]
    assert cli.main([*argv, "--reflexes", "slip,contact"]) == 0
    assert "dropped" in capsys.readouterr().out
    assert cli.main(["run", "--plant", "pymunk", "--disturb", "load_step:t=1,magnitude=x"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "disturbance.magnitude" in err
    assert cli.main(["run", "--reflexes", "sneeze"]) == 2
    assert "reflexes" in capsys.readouterr().err


def test_a_mass_step_gives_mujocos_constraint_constants_of_the_new_mass() -> None:
    """After a mass step the contacts are as stiff as for a model built with that mass.

    MuJoCo scales its constraints' regularisation by the bodies' inverse weights at qpos0; with
    the light object's, a 8x heavier one sank 3 mm in the first 10 ms (6x free fall).
    """
    pytest.importorskip("mujoco")
    from sim2d.plants.mujoco_ import MujocoPlant

    sc = default_scenario(plant="mujoco", disturbances="mass_step:t=0.02,magnitude=8")
    p = MujocoPlant(sc)
    tips, hold = _away(sc)
    before = p.model.body_invweight0[p._obj].copy()
    for _ in range(4):
        p.step(tips, hold, 0.0)
    heavy = MujocoPlant(default_scenario(plant="mujoco", mass=8 * sc.mass))
    assert p.model.body_mass[p._obj] == pytest.approx(8 * sc.mass)
    assert np.allclose(p.model.body_invweight0[p._obj], heavy.model.body_invweight0[heavy._obj], rtol=1e-9)
    assert not np.allclose(before, heavy.model.body_invweight0[heavy._obj])


def test_a_lone_finger_does_not_shove_the_object_away() -> None:
    """A holding set of one finger (its partner pulled off) cannot hold: it touches at F_MIN, not F_MAX."""
    pytest.importorskip("mujoco")
    from sim2d.plants.mujoco_ import F_MAX, F_MIN, MujocoPlant

    sc = default_scenario(plant="mujoco", disturbances="push_off:t=1.0,finger=2,duration=0.5")
    p = MujocoPlant(sc)
    tips = _surface_tips(sc)
    hold = np.array([True, False, True, False])
    t = tips.copy()
    t[[1, 3]] *= 1.3
    for _ in range(100):  # held by fingers 0 and 2 at about 1 N each
        o = p.step(t, hold, 0.0)
    assert 0.5 < o.normal_force[0] < 2.0
    pressed = []
    for _ in range(3):  # then finger 2 is pulled away: the GFO of finger 0 alone is infeasible
        pressed.append(p.step(t, hold, 0.0).normal_force[0])
        assert not p.grip.ok and p.grip.f_set[0] == F_MAX
    # it touches with F_MIN (or loses the object) instead of shoving it with F_MAX (3-4 N sensed)
    assert max(pressed) <= F_MIN * 1.2


def test_the_grip_squeezes_only_opposed_fingers() -> None:
    """The slip reflex's extra normal force is internal: a counted finger with no partner across keeps its force."""
    pytest.importorskip("mujoco")
    from sim2d.plants.mujoco_ import MujocoPlant

    sc = default_scenario(plant="mujoco", disturbances="push_off:t=0.5,finger=3,duration=5.0")
    p = MujocoPlant(sc)
    tips = _surface_tips(sc)
    hold = np.ones(4, bool)  # finger 3 is pulled off: 0 and 2 are opposed, 1 has no partner
    for _ in range(150):
        before = p.step(tips, hold, 0.0).normal_force.copy()
    assert p.grip.ok and before[3] == 0.0 and before[1] > 0.1
    after = p.step(tips, hold, 0.0, grip=3.0).normal_force
    assert after[0] > 2.0 * before[0] and after[2] > 2.0 * before[2]
    assert after[1] < 1.3 * before[1]  # (with the squeeze: about 3x, and it shoves the object towards 3)


def test_the_cpg_hold_ends_once_the_other_group_holds_firmly() -> None:
    """A finger lost for good holds the CPG only until the rescued group holds with every finger."""
    sc = default_scenario(reflexes="contact")
    ctl, (tick, hold) = _alone(sc)
    st = ctl.state
    paused = []
    for _ in range(60):  # finger 0 never comes back; group 2 touches once it holds
        h = st.hold.copy()
        h[0] = False
        tick(h)
        paused.append(bool(st.paused[0]))
    assert any(paused[:10])  # held while group 2 comes
    assert st.phase[1] == 2 and not any(paused[-20:])  # then group 2 holds firmly and the CPG goes on
