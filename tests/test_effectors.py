"""Surfaces, swappable end effectors and the payload metric (issue 13, points 2, 3 and 5).

References nobody here wrote: the vacuum-gripper load cases (Schmalz: pulled straight off, F = m g
S / n; along the wall, mu F = m g S / n), the Ixtur MAP-6 pull-vs-gap table and SpinybotII's
per-spine loads as the data file quotes them, and the lip leak's Poiseuille closed form.
Physics: MuJoCo C holds (all four effectors on, no gait), 2 s each, one batch of a few seconds,
and a plain-MuJoCo replay of an exported magnet gait.
"""

import tomllib

import numpy as np
import pytest

from wallbot_mjx.engines import mujoco_c
from wallbot_mjx.engines.fold import RunConfig
from wallbot_mjx.engines.open_loop import open_loop
from wallbot_mjx.export import layout, mjcf, replay
from wallbot_mjx.robot import adhesion, components, effectors, gait, limits, mass
from wallbot_mjx.robot.design import Design, Params
from wallbot_mjx.study import config, sampling

G = components.constant("physics", "gravity_m_s2")
CAP = adhesion.LOAD_FACTOR_CAP
BASE = Design.baseline()
# A claw foot needs a short lever and no press: its pull-off capacity (4 N) is smaller than the
# 1 mm press's reaction and than the peel moment of the cup's 12 mm lever under the weight's shear.
CLAW = BASE.replace(effector="claw", cup_press_m=0.0, cup_height_m=0.005)
MAGNET = BASE.replace(effector="magnet")
HOLDS = {
    ("magnet", "painted_steel"): MAGNET.replace(surface="painted_steel"),
    ("magnet", "glass"): MAGNET.replace(surface="glass"),
    ("magnet", "painted_wall"): MAGNET,  # not steel
    ("claw", "rough_concrete_brick"): CLAW.replace(surface="rough_concrete_brick"),
    ("claw", "glass"): CLAW.replace(surface="glass"),
}
ANGLES = (90.0, 180.0)  # vertical wall (shear), ceiling (pull-off)
HOLD = RunConfig(duration_s=2.0, hold=True)


def capacity(effector: str, surface: str) -> tuple[float, float]:
    return effectors.capacity_n(components.spec("effector", effector), components.spec("surface", surface))


def weight_n(d: Design) -> float:
    return float(mass.total_mass_kg(Params.from_designs(d))) * G


@pytest.fixture(scope="module")
def holds() -> dict:
    out, _ = mujoco_c.simulate_batch(list(HOLDS.values()), list(ANGLES), HOLD)
    return {(*key, angle): {k: float(np.asarray(v)[i, j]) for k, v in out.items()}
            for i, key in enumerate(HOLDS) for j, angle in enumerate(ANGLES)}


def test_the_default_surface_keeps_the_earlier_defaults():
    """painted_wall is the model's earlier friction 0.6 and 1.0 um lip gap (0.7 Ra): the same
    float32 numbers, so the baseline's runs are unchanged."""
    p = Params.from_designs(BASE)
    assert (BASE.surface, BASE.effector) == ("painted_wall", "suction_cup")
    assert float(p.friction) == np.float32(0.6) and float(p.lip_gap_um) == 1.0


def test_every_surface_and_effector_has_a_source():
    for table in ("surfaces", "effectors"):
        for name, entry in components.catalogue()[table].items():
            assert len(entry["source"]) > 40, (table, name)
    for name, s in components.catalogue()["surfaces"].items():
        assert {"friction", "ra_um", "claw_spine_load_n", "steel"} <= set(s), name
        assert not s["steel"] or "coating_mm" in s, name


@pytest.mark.parametrize("field, bad", [("surface", "ice"), ("effector", "glue")])
def test_an_unknown_surface_or_effector_is_a_one_line_error_naming_the_choices(field, bad):
    with pytest.raises(ValueError) as err:
        Design.from_dict({field: bad})
    message = str(err.value)
    assert "\n" not in message and bad in message
    assert all(choice in message for choice in components.choices(field))


def test_suction_holds_where_the_lip_leak_lets_the_pumps_win():
    """The data file's Poiseuille figures: two 370 pumps hold a 40 mm cup's lip to a gap of
    ~11 um and lose it by ~15 um; the gap is 0.7 Ra. So glass, paint, wood and smooth concrete
    (Ra <= 10 um, gap <= 7 um) hold the set point; rough concrete (35 um) and bark cannot."""
    held = {s: float(adhesion.held_vacuum_fraction(Params.from_designs(BASE.replace(surface=s))))
            for s in components.choices("surface")}
    assert {s for s, f in held.items() if f >= adhesion.LOAD_VACUUM} == {
        "glass", "painted_steel", "painted_wall", "wood", "smooth_concrete"}
    assert held["rough_concrete_brick"] < 0.5 and held["tree_bark"] < 0.5


def test_capacity_by_direction_follows_the_sources():
    """Magnet: Ixtur MAP-6's pull at the paint film's 0.1 mm air gap (79 N), 1/5 of it along the
    wall (ENES); nothing off steel. Claw: 40 spines x SpinybotII-class loads along the wall, a fifth
    of that straight off; nothing where no spine catches (glass, paint)."""
    pull, mu = capacity("magnet", "painted_steel")
    assert (pull, mu * pull) == pytest.approx((79.0, 15.8))
    assert capacity("magnet", "glass")[0] == 0.0
    for surface, spine_n in (("rough_concrete_brick", 0.5), ("tree_bark", 1.0)):
        pull, mu = capacity("claw", surface)
        assert (mu * pull, pull) == pytest.approx((40 * spine_n, 0.2 * 40 * spine_n))
    assert capacity("claw", "glass")[0] == capacity("claw", "painted_steel")[0] == 0.0


def test_effectors_replace_the_cup_its_pumps_and_valves():
    """A claw or magnet weighs what the data file says; the pumps and valves stay behind."""
    cup, claw = Params.from_designs(BASE), Params.from_designs(CLAW)
    expected = (4 * (float(mass.cup_mass_kg(cup)) - 0.03)
                + float(cup.n_pumps * cup.pump_mass_kg) + 4 * float(cup.valve_mass_kg))
    diff = float(mass.total_mass_kg(cup)) - float(mass.total_mass_kg(Params.from_designs(BASE.replace(effector="claw"))))
    assert diff == pytest.approx(expected, rel=1e-5)  # float32 sums of ~2 kg
    assert float(claw.pump_power_w) == float(claw.valve_power_w) == 0.0


def test_the_gait_dwells_follow_the_effector():
    """With short design dwells the attach dwell is the effector's time to 90 % of its hold (the
    cup's pump-down, a claw's or magnet's engage time x 0.9) and the release its decay to 10 %."""
    quick = dict(attach_dwell_s=0.01, release_dwell_s=0.01)
    for effector, attach, release in (("magnet", 0.9 * 0.05, 0.005 * np.log(10)), ("claw", 0.9 * 0.2, 0.05 * np.log(10)),
                                      ("suction_cup", None, 0.03 * np.log(10))):
        p = Params.from_designs(BASE.replace(effector=effector, **quick))
        tm = gait.timing(p)
        want = float(adhesion.load_wait_s(p)) if attach is None else attach
        assert (float(tm.attach), float(tm.release)) == pytest.approx((want, release), rel=1e-5)


def test_surface_effector_and_payload_are_sweep_axes():
    cfg = config.parse(tomllib.loads("""
name = "s"
samples = 9
sampler = "grid"
inclinations_deg = [90]
duration_s = 8.0
[design]
surface = ["glass", "painted_steel"]
effector = ["suction_cup", "magnet"]
payload_kg = [0.0, 0.5]
"""))
    points = sampling.points(cfg)[1:]  # after the baseline, design 0
    combos = {(q["surface"], q["effector"]) for q in points}
    assert combos == {(s, e) for s in ("glass", "painted_steel") for e in ("suction_cup", "magnet")}
    assert {q["payload_kg"] for q in points} == {0.0, 0.5}
    Params.from_designs([Design.from_dict(q) for q in points])  # every one resolves


def test_holds_on_its_surface_and_fails_elsewhere(holds):
    """A magnet holds on steel only; a claw on rough concrete, not on glass (nothing to catch:
    it slides off); on a ceiling four claws' 4 N pull-off cannot carry the ~20 N robot."""
    ok = [("magnet", "painted_steel", 90.0), ("magnet", "painted_steel", 180.0), ("claw", "rough_concrete_brick", 90.0)]
    for key in ok:
        assert not holds[key]["fell"] and not holds[key]["peeled"], key
        assert abs(holds[key]["climb_speed_m_s"]) < 5e-4, key  # soft-contact creep only (test_physics)
    for key in set(holds) - set(ok):
        assert holds[key]["fell"] and np.isnan(holds[key]["max_payload_kg"]), key  # none after a fall
    claw = Params.from_designs(HOLDS[("claw", "rough_concrete_brick")])
    assert 4 * float(adhesion.cup_force_n(claw)) < weight_n(HOLDS[("claw", "rough_concrete_brick")])


def test_magnet_pull_off_on_a_ceiling_is_a_quarter_of_the_weight(holds):
    """Load case I: upside down the four magnets carry the weight straight off, m g / 4 each
    (the robot is symmetric), so the margin is F / (m g / 4) with the Ixtur F."""
    d, run = HOLDS[("magnet", "painted_steel")], holds[("magnet", "painted_steel", 180.0)]
    # as tests/test_limits.py: statics exact for a still robot, 0.03 % measured there; 0.5 % is far
    # inside what a wrong load would make (a missed magnet, m g / 3: 33 %)
    assert run["min_pull_off_margin"] == pytest.approx(79.0 / (weight_n(d) / 4), rel=5e-3)


@pytest.mark.parametrize("key", [("magnet", "painted_steel"), ("claw", "rough_concrete_brick")])
def test_shear_on_a_wall_is_at_most_the_capacity_over_a_quarter_of_the_weight(holds, key):
    """Load cases II/III: along a vertical wall the effectors carry m g, so the most loaded one at
    least m g / 4 and the shear margin is at most (capacity along the wall) / (m g / 4): mu F of the
    sources (magnet 15.8 N, claw 20 N). Below it by the legs' squeeze along the wall, which is
    internal and smaller than the weight's share."""
    d, run = HOLDS[key], holds[(*key, 90.0)]
    pull, mu = capacity(d.effector, d.surface)
    bound = mu * pull / (weight_n(d) / 4)
    assert run["min_shear_margin"] <= bound * (1 + 1e-4)  # a strict bound; 1e-4: float32 sums
    assert run["min_shear_margin"] > 0.5 * bound


def test_max_payload_is_the_closed_form_of_the_margins(holds):
    """On a ceiling the pull-off case alone gives D = 4 F / (S g) - m (Schmalz case I solved for
    the mass); the metric is the smallest over the three cases, so at most that, and it equals
    limits.max_payload_kg of the run's margins."""
    d, run = HOLDS[("magnet", "painted_steel")], holds[("magnet", "painted_steel", 180.0)]
    m = weight_n(d) / G
    pull_off_only = 4 * 79.0 / (components.constant("safety_factors", "pull_off") * G) - m
    assert 0.0 < run["max_payload_kg"] <= pull_off_only * (1 + 5e-3)  # 5e-3: the pull-off margin's, above
    expected = limits.max_payload_kg(Params.from_designs(d), run["min_shear_margin"], run["min_pull_off_margin"],
                                     run["min_adhesion_margin"])
    assert run["max_payload_kg"] == pytest.approx(float(expected), rel=1e-5)


def test_carrying_the_max_payload_leaves_the_margins_at_the_safety_factors(holds):
    """The metric's claim checked in the physics: a hold with that payload on board has every margin
    at or above its safety factor, and the binding one near it."""
    keys = [("magnet", "painted_steel", 180.0), ("magnet", "painted_steel", 90.0)]
    loaded = [HOLDS[k[:2]].replace(payload_kg=holds[k]["max_payload_kg"]) for k in keys]
    out, _ = mujoco_c.simulate_batch(loaded, [90.0, 180.0], HOLD)
    factors = {m: components.constant("safety_factors", f) for m, f in (
        ("min_shear_margin", "shear"), ("min_pull_off_margin", "pull_off"), ("min_adhesion_margin", "combined"))}
    for i, (_, _, angle) in enumerate(keys):
        j = [90.0, 180.0].index(angle)
        worst = min(float(np.asarray(out[m])[i, j]) / s for m, s in factors.items())
        # >= 1 less 1 %: the payload moves the centre of mass a little (it rides on top of the
        # body, at its middle); <= 1.1: the effectors' own weight, left out of the carried mass,
        # makes the closed form err on the safe side by its share (2.4 % on the ceiling, 0.4 % on the wall)
        assert 0.99 <= worst <= 1.1, (angle, worst)


def _export(design: Design, folder, duration_s: float) -> None:
    """An export folder as `wallbot export` writes it, less the MJX prediction (metrics.json)."""
    table = open_loop(Params.from_designs(design), RunConfig(duration_s=duration_s).n_steps)
    scene = mjcf.scene_spec(design, 90.0, table)
    robot_xml, scene_xml = mjcf.mjcf(scene)
    layout.write(folder, {layout.ROBOT_XML: robot_xml, layout.SCENE_XML: scene_xml,
                          layout.GAIT_CSV: layout.gait_csv([a.name for a in scene.actuators], table),
                          layout.DESIGN_TOML: design.to_toml()})


def test_an_exported_magnet_gait_climbs_steel_in_plain_mujoco(tmp_path):
    """The export writes the magnet's force (the adhesion gain), its friction and its quick
    engagement (gait.csv), and plain MuJoCo climbs with it on steel. DS3218 servos: with the
    MG996R baseline's, carrying the magnets' 0.76 kg, it falls off the wall in the gait (measured)."""
    d = MAGNET.replace(surface="painted_steel", servo="ds3218")
    _export(d, tmp_path, 9.0)
    scene = (tmp_path / layout.ROBOT_XML).read_text() + (tmp_path / layout.SCENE_XML).read_text()
    assert 'gainprm="79"' in scene and 'friction="0.2' in scene
    names, ctrl, _ = layout.read_gait(tmp_path / layout.GAIT_CSV)
    hold = ctrl[:, [i for i, n in enumerate(names) if n.endswith("suction")]]
    rising = np.diff(hold, axis=0) > 0
    longest = max(len(run) for column in rising.T for run in "".join("1" if r else " " for r in column).split())
    assert longest == round(0.05 / 0.002)  # each engagement ramps over the magnet's 0.05 s, in 2 ms steps
    (run,) = replay.replay_folder(tmp_path, 90.0)
    assert not run["fell"] and not run["peeled"] and run["climb_speed_m_s"] > 1e-3


@pytest.fixture(scope="module")
def mjx_holds() -> dict:
    from wallbot_mjx.engines import mjx

    keys = [("magnet", "painted_steel"), ("claw", "rough_concrete_brick"), ("claw", "glass")]
    out, _ = mjx.simulate_batch([HOLDS[k] for k in keys], [90.0], HOLD)
    return {key: {k: float(np.asarray(v)[i, 0]) for k, v in out.items()} for i, key in enumerate(keys)}


@pytest.mark.slow  # one MJX compile (~1.5 min on 2 cores)
@pytest.mark.parametrize("key", [
    ("magnet", "painted_steel"), ("claw", "glass"),
    pytest.param(("claw", "rough_concrete_brick"), marks=pytest.mark.xfail(strict=True, reason=(
        "MJX-JAX lets a foot held by only a few newtons (the claw's 4 N; 8 N on bark) float off the "
        "wall and slide, where MuJoCo C and the export hold it; 20 N holds in both (measured)"))),
])
def test_mjx_holds_the_effectors_as_mujoco_c_does(holds, mjx_holds, key):
    """The MJX engine applies an effector's force and friction as the MuJoCo C one does
    (adhesion.wrench against the native actuator; the pairs' friction from Params)."""
    x, c = mjx_holds[key], holds[(*key, 90.0)]
    assert (bool(x["fell"]), bool(x["peeled"])) == (bool(c["fell"]), bool(c["peeled"])), key
    if not c["fell"]:
        # The shear margin binds on a wall: the engines agree on it as on a climb's power
        # (tests/test_export.py AGREEMENT, 2.5 %); 5 % leaves room for MuJoCo C's larger solver
        # budget settling the legs' squeeze a little differently.
        assert x["min_shear_margin"] == pytest.approx(c["min_shear_margin"], rel=0.05)
        # The payload follows it through D = m (margin / S - 1), with m ~1.9 kg and margin / S ~1:
        # the 5 % is ~0.1 kg (0.01 kg apart measured, of 0.07 kg)
        assert x["max_payload_kg"] == pytest.approx(c["max_payload_kg"], abs=0.1)
        # The tipping pull is ~1.3 N, the small difference of the wall's normal force and the
        # 79 N pull: compared as a load, 0.11 N apart measured (magnet), 0.25 N allowed
        pull = float(adhesion.cup_force_n(Params.from_designs(HOLDS[key])))
        assert pull / x["min_pull_off_margin"] == pytest.approx(pull / c["min_pull_off_margin"], abs=0.25)


@pytest.mark.slow  # Warp's CPU device: ~35 s of kernels and steps on 2 cores
def test_warp_holds_the_effectors_as_mujoco_c_does(holds):
    """The Warp engine runs the native adhesion actuator as MuJoCo C does: the same verdicts, and the
    binding shear margin within the engines' 2.5 % (magnet 2.084 vs 2.083, claw 3.237 vs 3.240 measured)."""
    pytest.importorskip("warp")
    from wallbot_mjx import engines

    keys = [("magnet", "painted_steel"), ("claw", "rough_concrete_brick"), ("claw", "glass")]
    out, _ = engines.choose("warp")([HOLDS[k] for k in keys], [90.0], HOLD)
    for i, key in enumerate(keys):
        c = holds[(*key, 90.0)]
        assert (bool(out["fell"][i, 0]), bool(out["peeled"][i, 0])) == (bool(c["fell"]), bool(c["peeled"])), key
        if not c["fell"]:
            assert float(out["min_shear_margin"][i, 0]) == pytest.approx(c["min_shear_margin"], rel=0.025), key
