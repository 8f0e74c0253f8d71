import subprocess
import sys

import numpy as np
import pytest

from sim2d import Phase, Scenario, ScenarioError, default_scenario, run_episode


@pytest.fixture(scope="module")
def calibrated():
    sc = default_scenario()
    return {D: run_episode(sc.with_(diameter=D, warmup=20.0, duration=40.0)) for D in (0.050, 0.075)}


def test_determinism():
    sc = default_scenario(duration=8.0, warmup=0.0)
    a, b = run_episode(sc), run_episode(sc)
    for name in ("u", "S", "angle", "q", "tips", "phase"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_free_fingers_never_touch(calibrated):
    for D, ep in calibrated.items():
        r = 0.5 * D
        radius = np.hypot(ep.tips[..., 0], ep.tips[..., 1])
        holding = ep.contact
        # a finger that does not hold the object is never inside or on the surface,
        # except at the two instants its radial approach/release meets the surface
        phase = ep.phase[:, [0, 1, 0, 1]]
        moving = (phase == Phase.APPROACH) | (phase == Phase.RELEASE)
        assert np.all(radius[~holding & ~moving] > r + 1e-6)
        assert np.all(radius[moving] >= r - 1e-9)
        # holding tips sit on the surface, also while joint 1 is clamped at its limit
        np.testing.assert_allclose(radius[holding], r, atol=1e-9)


def test_groups_overlap_object_never_dropped(calibrated):
    for ep in calibrated.values():
        rot = ep.phase == Phase.ROTATE
        first = np.argmax(rot.any(axis=1))
        assert np.all(rot[first:].any(axis=1)), "a tick with no group holding the object"
        both = rot.all(axis=1)
        assert both.any()  # overlaps exist: all four fingers hold


def test_no_feedback_gives_the_free_oscillator_cycle():
    sc = default_scenario(k_s=0.0, warmup=20.0, duration=40.0)
    cycles = [run_episode(sc.with_(diameter=D)).metrics().cycle for D in (0.050, 0.075)]
    assert cycles[0] == pytest.approx(cycles[1], abs=1e-9)
    assert cycles[0] == pytest.approx(9.78, abs=0.05)


def test_calibrated_feedback_adapts_to_size(calibrated):
    m50, m75 = calibrated[0.050].metrics(), calibrated[0.075].metrics()
    assert m75.cycle < m50.cycle
    assert m75.rotation_per_cycle < m50.rotation_per_cycle
    assert m75.contact_period < m50.contact_period
    assert m50.n_cycles >= 3 and m75.n_cycles >= 3


def test_joint1_limits(calibrated):
    ep50, ep75 = calibrated[0.050], calibrated[0.075]
    lim = ep50.scenario.hand.upper[0]
    assert ep50.q[:, :, 0].max() < lim - 1e-3  # the 50 mm grasp stays inside joint 1's range
    assert ep75.q[:, :, 0].max() == pytest.approx(lim, abs=1e-12)  # the 75 mm one reaches it (Fig 9 c)


def test_feedback_positive_and_joint1_dominates(calibrated):
    ep = calibrated[0.075]
    assert np.all(ep.S >= 0)
    hand = ep.scenario.hand
    m = np.minimum(ep.q - np.array(hand.lower), np.array(hand.upper) - ep.q)
    holding = ep.contact[:, 0]
    # while holding, joint 1 is the finger's limiting joint most of the time
    assert np.mean(np.argmin(m[holding, 0], axis=1) == 0) > 0.5


def test_scenario_validation_and_toml(tmp_path):
    with pytest.raises(ScenarioError, match="diameter"):
        Scenario(diameter=-0.05)
    with pytest.raises(ScenarioError, match="control_period"):
        Scenario(physics_dt=1e-3, control_period=2.5e-3)
    with pytest.raises(ScenarioError, match="feedback"):
        Scenario(feedback="literal")
    with pytest.raises(ScenarioError, match="k_s"):
        Scenario(k_s=float("nan"))
    sc = default_scenario(diameter_mm=75)
    assert sc.diameter == pytest.approx(0.075)
    path = tmp_path / "s.toml"
    path.write_text(sc.to_toml())
    assert Scenario.from_toml(path) == sc
    path.write_text("diameter_mm = 75\nspeed = 3\n")
    with pytest.raises(ScenarioError, match="speed"):
        Scenario.from_toml(path)
    path.write_text("[hand]\nl2 = -1.0\n")
    with pytest.raises(ScenarioError, match="hand"):
        Scenario.from_toml(path)


def test_dataframe():
    pytest.importorskip("pandas")
    ep = run_episode(default_scenario(duration=2.0, warmup=0.0))
    df = ep.to_dataframe()
    assert len(df) == ep.t.size and {"y1", "S1", "q1_1", "phase2", "omega_cmd"} <= set(df.columns)


def test_cli_gif(tmp_path):
    pytest.importorskip("matplotlib")
    gif = tmp_path / "ep.gif"
    r = subprocess.run(
        [sys.executable, "-m", "sim2d", "run", "--diameter-mm", "75", "--duration", "3", "--gif", str(gif)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert gif.stat().st_size > 1000 and "cycle" in r.stdout
    bad = subprocess.run([sys.executable, "-m", "sim2d", "run", "--diameter-mm", "-3"], capture_output=True, text=True)
    assert bad.returncode == 2 and "diameter" in bad.stderr


pymunk = pytest.importorskip("pymunk")


def _pymunk_episode(mu):
    sc = default_scenario(plant="pymunk", load_torque=0.002, mu=mu, duration=12.0, warmup=0.0, diameter=0.05)
    return run_episode(sc)


def test_pymunk_deterministic():
    sc = default_scenario(plant="pymunk", load_torque=0.002, duration=3.0, warmup=0.0)
    a, b = run_episode(sc), run_episode(sc)
    assert np.array_equal(a.angle, b.angle) and np.array_equal(a.normal_force, b.normal_force)


def test_pymunk_grip_holds_and_turns():
    ep = _pymunk_episode(0.8)
    hold = ep.contact
    assert hold.any()
    assert ep.gfo_ok.all()
    # only the impact transients at touch-down slip (about 2 % of the holding finger-ticks)
    assert ((ep.slip > 1e-3) & hold).sum() <= 0.05 * hold.sum()
    assert ep.angle[-1] > 0.5  # the object turned
    ft, fn = np.abs(ep.tangential_force[hold]), ep.normal_force[hold]
    # Coulomb: inside the friction cone (5 % for forces averaged over a tick while a releasing
    # tip slides off, the normal direction turning during the tick)
    assert np.all(ft <= 0.8 * 1.05 * fn + 1e-6)
    assert np.mean(ft <= 0.8 * fn + 1e-6) > 0.95


def test_pymunk_low_mu_slips_when_gfo_infeasible():
    ep = _pymunk_episode(0.005)
    hold = ep.contact.any(axis=1)
    bad = ~ep.gfo_ok
    slipping = ((ep.slip > 1e-3) & ep.contact).any(axis=1)
    assert bad.sum() > 0.5 * hold.sum()
    # the ticks the GFO calls infeasible are (nearly all) ticks where the fingers slip
    assert (slipping & bad).sum() >= 0.8 * bad.sum()
    assert (slipping & ~bad).sum() <= 0.05 * max(1, slipping.sum())
