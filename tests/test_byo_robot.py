"""Bring your own robot: a description file (TOML beside an MJCF), the generic leg IK, the
entry point group, and the example quadruped quad3 (3-DOF legs) walking through the CLI.

One compiled quad3 evaluator (horizon 2 s, batch 16) serves the shipped sweep spec and the
stand and trot checks."""

import math
import re
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from gaitjax.errors import UserError

ROOT = Path(__file__).resolve().parents[1]
QUAD3 = ROOT / "models" / "examples" / "quad3.toml"
SPEC = ROOT / "sweeps" / "example_quad3.toml"
DURATION, SETTLE, BATCH = 2.0, 0.5, 16  # those of sweeps/example_quad3.toml (a 4 x 4 grid)


def gaitjax(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "gaitjax.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


@pytest.fixture(scope="module")
def quad3():
    from gaitjax.robots import get_robot

    return get_robot(str(QUAD3))


# ----------------------------------------------------------------------------------------------
# The description file


def test_quad3_description_loads_with_its_legs_motor_stand_and_fall_rules(quad3, monkeypatch):
    from gaitjax.robots import get_robot

    r = quad3
    assert r.name == "quad3" and r.legs == ("FL", "FR", "HL", "HR")
    assert r.nu == 12 and r.actuator_joints[:3] == ("FL_abd", "FL_hip", "FL_knee")
    assert r.mj_model.nu == 12 and 5.0 < r.total_mass < 7.0
    assert (r.motor.k_t, r.motor.resistance, r.motor.torque_limit) == (0.45, 0.3, 8.0)
    assert r.fall_tilt == pytest.approx(math.radians(60.0)) and r.fall_height == 0.10
    assert r.servo_defaults == {"kp": 30.0, "kd": 0.5}
    q = r.stand_qpos()
    assert q.shape == (r.mj_model.nq,) and q[2] == pytest.approx(0.222)
    np.testing.assert_allclose(q[r.act_qpos].reshape(4, 3), [[0.0, -0.841069, 1.682137]] * 4)
    # standing feet: 0.20 m below each leg origin (its abduction axis), 0.04 m outboard of it
    np.testing.assert_allclose(r.leg_ik.feet_stand[:, 2] - r.leg_ik.origins[:, 2], -0.20, atol=1e-5)
    np.testing.assert_allclose(r.leg_ik.y_stand, [0.04, -0.04, 0.04, -0.04], atol=1e-9)
    # loaded once per resolved path, from a relative or an absolute name alike
    assert get_robot(str(QUAD3)) is r
    monkeypatch.chdir(QUAD3.parent)
    assert get_robot("quad3.toml") is r


def test_a_leg_named_otherwise_takes_the_ellipse_gait_role(tmp_path):
    from gaitjax.robots.description import load_description

    shutil.copy(QUAD3.with_suffix(".xml"), tmp_path / "quad3.xml")
    text = QUAD3.read_text().replace("[legs.HR]", '[legs.rear_right]\nrole = "HR"')
    # the renamed leg comes first in the file, and still ends up last (gait order)
    head, _, rest = text.partition("[legs.FL]")
    block = rest[rest.index("[legs.rear_right]"):rest.index("[motor]")]
    text = head + block + "[legs.FL]" + rest.replace(block, "")
    (tmp_path / "r.toml").write_text(text)
    r = load_description(tmp_path / "r.toml")
    assert r.legs == ("FL", "FR", "HL", "HR") and r.foot_sites[3] == "HR_foot"


# ----------------------------------------------------------------------------------------------
# The generic leg IK

L1, L2 = 0.12, 0.14  # the planar test leg: thigh and shank (m)


def two_link_ik(x, z):
    """Hip and knee angles (from straight down, positive forward; knee behind the hip) that put
    the foot of a planar two-link leg at (x, z) from the hip: the law of cosines."""
    c = (x * x + z * z - L1**2 - L2**2) / (2 * L1 * L2)
    knee = np.arccos(c)
    hip = np.arctan2(x, -z) - np.arctan2(L2 * np.sin(knee), L1 + L2 * np.cos(knee))
    return hip, knee


def planar_quad(tmp_path) -> Path:
    """A quadruped with 2-DOF planar legs (hip, knee; axis -y) and its description file."""
    legs = ""
    for name, x, y in (("FL", 0.15, 0.1), ("FR", 0.15, -0.1), ("HL", -0.15, 0.1), ("HR", -0.15, -0.1)):
        legs += f"""
      <body name="{name}_thigh" pos="{x} {y} 0">
        <joint name="{name}_hip" axis="0 -1 0" range="-2 2"/>
        <geom type="capsule" size="0.01" fromto="0 0 0 0 0 -{L1}" mass="0.2"/>
        <body name="{name}_shank" pos="0 0 -{L1}">
          <joint name="{name}_knee" axis="0 -1 0" range="0 2.8"/>
          <geom type="capsule" size="0.01" fromto="0 0 0 0 0 -{L2}" mass="0.1"/>
          <geom name="{name}_foot" type="sphere" size="0.015" pos="0 0 -{L2}" mass="0.02"/>
          <site name="{name}_foot" pos="0 0 -{L2}"/>
        </body>
      </body>"""
    motors = "".join(f'<motor joint="{n}_{j}"/>' for n in ("FL", "FR", "HL", "HR") for j in ("hip", "knee"))
    (tmp_path / "planar.xml").write_text(f"""<mujoco model="planar">
  <compiler angle="radian" autolimits="true"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="base" pos="0 0 0.3"><freejoint/><geom type="box" size="0.2 0.1 0.03" mass="2"/>{legs}
    </body>
  </worldbody>
  <actuator>{motors}</actuator>
</mujoco>""")
    hip, knee = two_link_ik(0.0, -0.2)
    legs_toml = "".join(f'\n[legs.{n}]\njoints = ["{n}_hip", "{n}_knee"]\nfoot = "{n}_foot"\n'
                        for n in ("FL", "FR", "HL", "HR"))
    (tmp_path / "planar.toml").write_text(textwrap.dedent(f"""\
        mjcf = "planar.xml"
        base_body = "base"
        leg_length = 0.2
        foot_radius = 0.015
        [motor]
        k_t = 0.1
        resistance = 0.2
        torque_limit = 5.0
        [stand]
        joints = [{float(hip)!r}, {float(knee)!r}]
        """) + legs_toml)
    return tmp_path / "planar.toml"


def test_leg_ik_of_a_planar_two_link_leg_matches_the_law_of_cosines(tmp_path):
    import jax

    from gaitjax.robots.description import load_description

    r = load_description(planar_quad(tmp_path))
    assert r.stand_qpos()[2] == pytest.approx(0.2 + 0.015 + 0.002)  # height from the feet
    ik = jax.jit(r.leg_ik)
    rng = np.random.default_rng(1)
    for _ in range(5):  # feet within 6 cm of the standing foot, every leg its own target,
        # inside 90 % of the full reach (at full reach the leg is singular)
        feet = np.stack([rng.uniform(-0.06, 0.06, 4), -0.19 + rng.uniform(-0.04, 0.04, 4)], -1)
        assert np.hypot(feet[:, 0], feet[:, 1]).max() < 0.9 * (L1 + L2)
        q = np.asarray(ik(feet.astype(np.float32))).reshape(4, 2)  # actuator order: hip, knee
        hip, knee = two_link_ik(feet[:, 0], feet[:, 1])
        np.testing.assert_allclose(q[:, 0], hip, atol=2e-4)
        np.testing.assert_allclose(q[:, 1], knee, atol=2e-4)


def test_leg_ik_round_trip_of_quad3_feet_over_reachable_targets(quad3):
    import jax

    ik = quad3.leg_ik
    round_trip = jax.jit(lambda feet: ik.feet_in_plane(ik.fk(ik.solve(feet))))
    rng = np.random.default_rng(0)
    worst = 0.0
    for _ in range(10):
        feet = np.stack([rng.uniform(-0.08, 0.08, 4), rng.uniform(-0.26, -0.14, 4)], -1)
        worst = max(worst, float(np.abs(np.asarray(round_trip(feet.astype(np.float32))) - feet).max()))
    assert worst < 1e-4
    # the joints come back in actuator order, the out-of-plane foot coordinate kept
    q = np.asarray(jax.jit(ik.solve)(np.array([[0.05, -0.18]] * 4, np.float32)))
    targets = np.asarray(jax.jit(ik)(np.array([[0.05, -0.18]] * 4, np.float32)))
    np.testing.assert_allclose(targets, q.reshape(-1), atol=1e-7)  # quad3: actuators leg by leg
    feet = np.asarray(jax.jit(ik.fk)(q))
    np.testing.assert_allclose(feet[:, 1] - ik.origins[:, 1], ik.y_stand, atol=1e-4)


def test_leg_ik_maps_its_solution_onto_the_mjcf_actuator_order(tmp_path, quad3):
    """Actuators listed knees first, in reverse leg order: targets follow the MJCF's order."""
    import jax

    from gaitjax.robots.description import load_description

    xml = QUAD3.with_suffix(".xml").read_text()
    head, rest = xml.split("<actuator>")
    body, tail = rest.split("</actuator>")
    lines = [ln for ln in body.splitlines() if ln.strip()]
    order = [ln for kind in ("knee", "hip", "abd") for ln in reversed(lines) if f'_{kind}"' in ln]
    assert len(order) == 12
    (tmp_path / "quad3.xml").write_text(head + "<actuator>\n" + "\n".join(order) + "\n</actuator>" + tail)
    (tmp_path / "q.toml").write_text(QUAD3.read_text())
    r = load_description(tmp_path / "q.toml")
    assert r.actuator_joints != quad3.actuator_joints
    assert sorted(r.actuator_joints) == sorted(quad3.actuator_joints)
    feet = np.array([[0.05, -0.18], [-0.03, -0.21], [0.02, -0.2], [0.0, -0.16]], np.float32)
    q_legs = np.asarray(jax.jit(r.leg_ik.solve)(feet))  # (leg, joint), legs FL FR HL HR
    by_joint = {j: q_legs[i // 3, i % 3] for i, j in enumerate(quad3.actuator_joints)}
    np.testing.assert_allclose(np.asarray(jax.jit(r.leg_ik)(feet)),
                               [by_joint[j] for j in r.actuator_joints], atol=1e-7)
    np.testing.assert_array_equal(r.act_qpos, [quad3.mj_model.joint(j).qposadr[0] for j in r.actuator_joints])


def test_leg_ik_derivative_is_that_of_the_solution(quad3):
    """The foot-path gait's target velocities: the jvp (L4) against central differences."""
    import jax

    ik = jax.jit(quad3.leg_ik)
    feet = np.array([[0.03, -0.19], [-0.04, -0.22], [0.0, -0.17], [0.06, -0.2]], np.float32)
    dfeet = np.array([[1.0, 0.5], [-0.3, 1.0], [0.8, -0.6], [0.2, 0.2]], np.float32)
    _, tangent = jax.jit(lambda f, df: jax.jvp(quad3.leg_ik, (f,), (df,)))(feet, dfeet)
    h = 1e-3
    fd = (np.asarray(ik(feet + h * dfeet), np.float64) - np.asarray(ik(feet - h * dfeet))) / (2 * h)
    assert np.abs(fd).max() > 1.0  # the joints do move
    np.testing.assert_allclose(np.asarray(tangent), fd, atol=0.02 * np.abs(fd).max())


def test_leg_ik_out_of_reach_stays_finite_and_inside_the_joint_ranges(quad3):
    import jax

    ik = quad3.leg_ik
    q = np.asarray(jax.jit(ik.solve)(np.array([[0.0, -1.0], [0.5, 0.0], [0.0, 0.0], [-0.3, -0.3]], np.float32)))
    assert np.all(np.isfinite(q))
    assert np.all(q >= ik.q_lo - 1e-6) and np.all(q <= ik.q_hi + 1e-6)


# ----------------------------------------------------------------------------------------------
# quad3 through the CLI: the shipped spec, then standing and trotting on the same evaluator


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    from gaitjax.cli import main

    d = tmp_path_factory.mktemp("byo")
    out, png = d / "q3.h5", d / "q3.png"
    rc = main(["sweep", str(SPEC), "-o", str(out), "--plot", str(png), "--chunk", str(BATCH), "-q"])
    return {"rc": rc, "out": out, "png": png}


def test_shipped_spec_sweeps_quad3_and_writes_the_heat_map(swept):
    import xarray as xr

    assert swept["rc"] == 0 and swept["png"].stat().st_size > 10_000
    ds = xr.open_dataset(swept["out"], engine="h5netcdf")
    assert ds["cot"].shape == (4, 4)
    dist = ds["distance"].sel({"ellipse.lag": math.pi}, method="nearest").values
    assert np.all(dist > 0.3)  # every trot of the grid walks forward
    assert int(ds["fell"].sum()) == 0 and np.isfinite(ds["cot"].values).any()


@pytest.fixture(scope="module")
def stand_and_trot(swept):
    from gaitjax.rollout import rollout_keys
    from gaitjax.registry import get_evaluator

    ev = get_evaluator(str(SPEC.parent.joinpath("..", "models", "examples", "quad3.toml").resolve()),
                       "ellipse", DURATION, SETTLE)
    a = np.zeros(BATCH, np.float32)
    a[1] = 0.3  # row 0 stands (a zero path), row 1 trots; the rest pad the batch
    flat = {"ellipse.a": a, "ellipse.b": np.where(a > 0, 0.15, 0.0).astype(np.float32),
            "ellipse.period": np.full(BATCH, 0.35, np.float32),
            "ellipse.lag": np.full(BATCH, np.pi, np.float32),
            "ellipse.symmetry": np.ones(BATCH, np.float32)}
    return ev.evaluate(flat, rollout_keys(3, range(BATCH)))


def test_quad3_stands_on_its_standing_pose(stand_and_trot):
    out = {k: v[0] for k, v in stand_and_trot.items()}
    assert out["fell"] == 0
    assert 0.20 < out["height"] < 0.23  # standing 0.222 m; the servo sags it under 5.8 kg
    assert out["tilt_max"] < 0.05 and abs(out["distance"]) < 0.02


def test_quad3_trots_forward_without_falling(stand_and_trot):
    out = {k: v[1] for k, v in stand_and_trot.items()}
    assert out["fell"] == 0 and out["height"] > 0.2
    assert out["distance"] > 0.5  # in 2 s, about 0.15 m per stride at period 0.35 s
    assert abs(out["lateral"]) < 0.25 * out["distance"]
    assert np.isfinite(out["cot"])


# ----------------------------------------------------------------------------------------------
# Bad inputs: one line on stderr, exit status 2


def spec_for(tmp_path, robot: str) -> Path:
    p = tmp_path / "spec.toml"
    p.write_text(f'robot = "{robot}"\ngait = "ellipse"\nduration = 1.0\nsettle = 0.5\n')
    return p


XML = QUAD3.with_suffix(".xml").name
#: case -> (file changed, old text, new text, what the message says)
BAD = {
    "unknown joint": ("toml", '"FL_knee"]', '"FL_kne"]', "leg FL: joint 'FL_kne' is not in quad3.xml"),
    "unknown site": ("toml", 'foot = "HL_foot"', 'foot = "HL_toe"', "leg HL: foot site 'HL_toe' is not in quad3.xml"),
    "unknown body": ("toml", 'base_body = "torso"', 'base_body = "trunk"', "base body 'trunk' is not in quad3.xml"),
    "unequal DOF": ("toml", '["HR_abd", "HR_hip", "HR_knee"]', '["HR_hip", "HR_knee"]',
                    "legs of unequal DOF (FL 3, FR 3, HL 3, HR 2 joints)"),
    "joint of another leg": ("toml", '["HR_abd", "HR_hip", "HR_knee"]', '["HR_abd", "HR_hip", "HL_knee"]',
                             "leg HR: joint 'HL_knee' is already in leg HL"),
    "stand too high": ("toml", "height = 0.222", "height = 0.42",
                       "standing pose unreachable: foot 'FL_foot' is 0.2 m above the ground"),
    "stand in the floor": ("toml", "height = 0.222", "height = 0.19",
                           "standing pose unreachable: foot 'FL_foot' is 0.03 m into the ground"),
    "stand out of range": ("toml", "1.682137]", "2.9]",
                           "standing pose unreachable: joint 'FL_knee' at 2.9 is outside its range [0.1, 2.6]"),
    "unknown key": ("toml", "foot_radius = 0.02", "foot_radius = 0.02\nfoot_radii = 1", "unknown key 'foot_radii'"),
    "negative motor constant": ("toml", "k_t = 0.45", "k_t = -0.45", "'motor.k_t' must be > 0"),
    "actuator off the legs": ("xml", '<site name="imu"', '<body name="tail"><joint name="tail" axis="0 1 0"/>'
                              '<geom size="0.01" mass="0.01"/></body><site name="imu"',
                              "actuator 'tail' of quad3.xml drives joint 'tail', which no leg lists"),
    "geared actuator": ("xml", 'joint="FR_hip"/>', 'joint="FR_hip" gear="9"/>',
                        "actuator 'FR_hip' of quad3.xml is not a plain torque motor"),
    "joint without actuator": ("xml", '<motor name="HL_knee" joint="HL_knee"/>', "",
                               "joint 'HL_knee' of leg HL has no actuator in quad3.xml"),
    "ball joint": ("xml", '<joint name="FR_knee" class="knee"/>', '<joint name="FR_knee" type="ball"/>',
                   "leg FR: joint 'FR_knee' is a ball joint; an actuated leg joint must be a hinge or a slide"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_description_is_one_line_with_status_2(tmp_path, capsys, case):
    from gaitjax.cli import main

    which, old, new, expect = BAD[case]
    texts = {"toml": QUAD3.read_text(), "xml": QUAD3.with_suffix(".xml").read_text()}
    assert old in texts[which]
    texts[which] = texts[which].replace(old, new, 1)
    if case == "actuator off the legs":
        texts["xml"] = texts["xml"].replace("</actuator>", '<motor name="tail" joint="tail"/></actuator>')
    (tmp_path / "bad.toml").write_text(texts["toml"])
    (tmp_path / XML).write_text(texts["xml"])
    rc = main(["check", str(spec_for(tmp_path, "bad.toml"))])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("gaitjax: error: ")
    assert "bad.toml" in err and expect in err, err


def test_missing_description_file_is_named_relative_to_the_spec(tmp_path):
    sub = tmp_path / "sweeps"
    sub.mkdir()
    r = gaitjax("check", str(spec_for(sub, "../robots/nope.toml")))
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert "robot description '../robots/nope.toml' not found" in r.stderr
    assert str(tmp_path / "robots" / "nope.toml") in r.stderr


def test_check_and_params_accept_a_description_path(tmp_path):
    r = gaitjax("check", str(SPEC))
    assert r.returncode == 0 and "quad3.toml / ellipse, grid 4 x 4 = 16 rollouts" in r.stdout, r.stderr
    r = gaitjax("params", "models/examples/quad3.toml", "ellipse", cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "ellipse.period" in r.stdout and "ground.friction" in r.stdout
    assert re.search(r"^  servo\.kp +default 30\.0 ", r.stdout, re.M), r.stdout


# ----------------------------------------------------------------------------------------------
# Robots registered by other packages (entry point group gaitjax.robots)


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """A distribution on sys.path with two entry points: a factory building a robot from a
    description (renamed, as a package would) and a module that fails to import."""
    dist = tmp_path / "myquad_pkg-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: myquad-pkg\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text(
        "[gaitjax.robots]\nmyquad = myquad_robot:make\nbroken = myquad_missing:make\n")
    (tmp_path / "myquad_robot.py").write_text(textwrap.dedent(f"""\
        import dataclasses
        from gaitjax.robots.description import load_description

        def make():
            return dataclasses.replace(load_description({str(QUAD3)!r}), name="myquad")
        """))
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path


def test_entry_point_robot_is_listed_found_and_runs_the_ellipse_gait(plugin):
    from gaitjax.registry import REGISTRY
    from gaitjax.robots import get_robot

    assert "myquad" in REGISTRY.robots() and "minitaur" in REGISTRY.robots()
    r = get_robot("myquad")
    assert r.name == "myquad" and r.legs == ("FL", "FR", "HL", "HR") and get_robot("myquad") is r
    assert "ellipse.period" in REGISTRY.param_set("myquad", "ellipse").names


def test_broken_entry_point_is_a_one_line_user_error(plugin):
    from gaitjax.robots import get_robot

    with pytest.raises(UserError, match=r"robot 'broken' \(entry point gaitjax.robots: "
                                        r"myquad_missing:make\): cannot load it \(ModuleNotFoundError") as e:
        get_robot("broken")
    assert "\n" not in str(e.value)
    with pytest.raises(UserError, match="unknown robot 'nosuch'.*myquad"):
        get_robot("nosuch")
