"""The ZRP file format: reading, writing, units, and one test per bad-input class."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

import zrp
from zrp.units import FORCE_UNITS, LENGTH_UNITS, STANDARD_GRAVITY, Units

GOOD = """
name = "two-link"
units = { length = "in", force = "lbf" }

[hand]
axial = [0.0, 0.0, -1.0]
transverse = [0.0, -1.0, 0.0]

[[joint]]
name = "waist"
type = "R"
axis = [0.0, 0.0, 1.0]
c = [0.0, 5.0, 0.0]
d = [0.0, 5.0, 0.0]
b = [0.0, 10.0, 0.0]
weight = 10.0
inertia = [0.230, 0.005, 0.230, 0.0, 0.0, 0.0]

[[joint]]
name = "slide"
type = "P"
axis = [1.0, 0.0, 0.0]
c = [4.0, 0.0, 0.0]
d = [1.0, 0.0, 0.0]
mass = 0.02
inertia = [0.01, 0.02, 0.02, 0.001, 0.0, 0.0]
collar = "distal"
limits = [-2.0, 6.0]
"""


def _bad(replace_from: str, replace_to: str) -> str:
    assert replace_from in GOOD, replace_from
    return GOOD.replace(replace_from, replace_to, 1)


def test_paper_arm_tables_as_printed(puma):
    """Tables 1 and 2: weights in lbf, lengths in inches, hand at (17, 10, -22)."""
    assert puma.n == 6 and puma.joint_types == ("R",) * 6
    assert puma.units == Units("in", "lbf")
    np.testing.assert_array_equal(puma.hand_point, [17.0, 10.0, -22.0])
    np.testing.assert_allclose(puma.mass * 386.08858267716535, [10, 16, 12, 1, 1, 6], rtol=1e-15)
    np.testing.assert_array_equal(puma.b[1], [17.0, 0.0, 0.0])
    np.testing.assert_array_equal(np.diag(puma.inertia[2]), [1.405, 1.585, 0.034])
    np.testing.assert_array_equal(puma.gravity, [0.0, 0.0, -386.08858267716535])


def test_paper_arm_warns_about_link_4():
    """Link 4 (joint 3) violates the triangle inequality: a warning naming it, as printed."""
    with pytest.warns(zrp.NonPhysicalInertiaWarning, match=r"joint 3 \(elbow\).*link 4.*1\.405"):
        zrp.load(zrp.examples.path())
    with pytest.raises(zrp.ModelError, match=r"link 4 violates the triangle inequality"):
        zrp.load(zrp.examples.path(), strict=True)


def test_round_trip_is_exact(tmp_path):
    arm = zrp.loads(GOOD)
    path = tmp_path / "arm.toml"
    zrp.dump(arm, path)
    back = zrp.load(path)
    assert back.isclose(arm, rtol=0.0)
    assert back.joint_names == ("waist", "slide")
    assert back.collars == ("proximal", "distal")
    np.testing.assert_array_equal(back.limits[1], [-2.0, 6.0])
    assert back.units == arm.units and back.name == "two-link"
    paper = zrp.examples.puma_type()
    with pytest.warns(zrp.NonPhysicalInertiaWarning, match="link 4"):
        assert zrp.loads(zrp.dumps(paper)).isclose(paper, rtol=0.0)


def test_weight_converts_with_standard_gravity_in_file_units():
    arm = zrp.loads(GOOD)
    assert arm.mass[0] == pytest.approx(10.0 / 386.08858267716535, rel=1e-15)
    si = zrp.loads(GOOD.replace('units = { length = "in", force = "lbf" }', ""))
    assert si.mass[0] == pytest.approx(10.0 / STANDARD_GRAVITY, rel=1e-15)
    np.testing.assert_allclose(si.gravity, [0, 0, -STANDARD_GRAVITY])


def test_unit_conversion_factors():
    """The one place units change: 1 in = 0.0254 m, 1 lbf = 4.4482216152605 N (exact)."""
    assert LENGTH_UNITS["in"] == 0.0254 and LENGTH_UNITS["ft"] == 0.3048
    assert FORCE_UNITS["lbf"] == pytest.approx(4.4482216152605, rel=1e-15)
    u = Units("in", "lbf")
    assert u.standard_gravity == pytest.approx(386.08858267716535, rel=1e-15)
    # a weight of 1 lbf is 0.45359237 kg
    assert (1.0 / u.standard_gravity) * u.mass_to_si == pytest.approx(0.45359237, rel=1e-14)
    # 1 lb-in-s^2 = 0.1129848290276167 kg m^2
    assert u.inertia_to_si == pytest.approx(0.1129848290276167, rel=1e-14)
    arm = zrp.loads(GOOD)
    si = arm.to_si()
    np.testing.assert_allclose(si.c, arm.c * 0.0254, rtol=1e-15)
    np.testing.assert_allclose(si.limits[1], arm.limits[1] * 0.0254, rtol=1e-15)
    np.testing.assert_allclose(si.gravity, [0, 0, -STANDARD_GRAVITY], rtol=1e-15)
    assert si.to_units(arm.units).isclose(arm, rtol=1e-14)


BAD_INPUTS = [
    # (description, replace this, with that, message must match)
    ("non-unit axis", "axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, 2.0]",
     r"joint 1 \(waist\): axis: must be a unit vector, got \[0.0, 0.0, 2.0\]"),
    ("zero axis", "axis = [0.0, 0.0, 1.0]", "axis = [0.0, 0.0, 0.0]",
     r"joint 1 \(waist\): axis: zero vector"),
    ("b != c + d", "b = [0.0, 10.0, 0.0]", "b = [0.0, 11.0, 0.0]",
     r"joint 1 \(waist\): b: must equal c \+ d = \[0.0, 10.0, 0.0\]"),
    ("non-symmetric inertia", "inertia = [0.230, 0.005, 0.230, 0.0, 0.0, 0.0]",
     "inertia = [[0.23, 0.1, 0.0], [0.0, 0.005, 0.0], [0.0, 0.0, 0.23]]",
     r"joint 1 \(waist\): inertia: not symmetric"),
    ("non-positive-definite inertia", "inertia = [0.230, 0.005, 0.230, 0.0, 0.0, 0.0]",
     "inertia = [0.230, -0.005, 0.230, 0.0, 0.0, 0.0]",
     r"joint 1 \(waist\): inertia: not positive semi-definite"),
    ("negative mass", "mass = 0.02", "mass = -0.02",
     r"joint 2 \(slide\): mass: must be >= 0, got -0.02"),
    ("negative weight", "weight = 10.0", "weight = -1.0",
     r"joint 1 \(waist\): weight: must be >= 0, got -1.0"),
    ("wrong vector length", "c = [0.0, 5.0, 0.0]", "c = [0.0, 5.0]",
     r"joint 1 \(waist\): c: expected a list of 3 numbers"),
    ("NaN", "d = [0.0, 5.0, 0.0]", "d = [0.0, nan, 0.0]",
     r"joint 1 \(waist\): d: NaN or inf"),
    ("inf", "d = [0.0, 5.0, 0.0]", "d = [0.0, inf, 0.0]",
     r"joint 1 \(waist\): d: NaN or inf"),
    ("unknown type", 'type = "P"', 'type = "S"',
     r"joint 2 \(slide\): type: unknown joint type 'S'; valid: \['R', 'P'\]"),
    ("unknown unit", 'length = "in"', 'length = "furlong"',
     r"units.length: unknown unit 'furlong'; valid: \['m', 'mm', 'in', 'ft'\]"),
    ("unknown force unit", 'force = "lbf"', 'force = "kgf"',
     r"units.force: unknown unit 'kgf'; valid: \['N', 'lbf'\]"),
    ("unknown key", 'collar = "distal"', 'collar = "distal"\nspring = 3.0',
     r"joint 2 \(slide\): joint: unknown key 'spring'"),
    ("unknown top-level key", 'name = "two-link"', 'name = "two-link"\ncolour = "red"',
     r"unknown key 'colour'"),
    ("hand not orthonormal", "transverse = [0.0, -1.0, 0.0]", "transverse = [0.0, -0.6, -0.8]",
     r"hand: axial .* and transverse .* are not orthogonal"),
    ("hand not unit", "axial = [0.0, 0.0, -1.0]", "axial = [0.0, 0.0, -2.0]",
     r"hand.axial: must be a unit vector"),
    ("both weight and mass", "weight = 10.0", "weight = 10.0\nmass = 1.0",
     r"joint 1 \(waist\): weight: give exactly one of 'weight' and 'mass'"),
    ("missing field", "d = [1.0, 0.0, 0.0]\n", "",
     r"joint 2 \(slide\): d: missing"),
    ("unknown collar", 'collar = "distal"', 'collar = "middle"',
     r"joint 2 \(slide\): collar: unknown collar 'middle'; valid: \['proximal', 'distal'\]"),
    ("collar on a revolute joint", "weight = 10.0", 'weight = 10.0\ncollar = "distal"',
     r"joint 1 \(waist\): collar: only prismatic joints have a collar"),
    ("limits reversed", "limits = [-2.0, 6.0]", "limits = [6.0, -2.0]",
     r"joint 2 \(slide\): limits: lower > upper"),
    ("not a number", "weight = 10.0", 'weight = "ten"',
     r"joint 1 \(waist\): weight: expected a number, got 'ten'"),
    ("malformed TOML", "[[joint]]", "[[joint]",
     r"not valid TOML"),
    # found by an adversarial run: each was a traceback
    ("type a list", 'type = "R"', 'type = ["R"]',
     r"joint 1 \(waist\): type: unknown joint type \['R'\]; valid: \['R', 'P'\]"),
    ("collar a list", 'collar = "distal"', 'collar = ["distal"]',
     r"joint 2 \(slide\): collar: unknown collar \['distal'\]"),
    ("unit a table", 'length = "in"', 'length = { a = 1 }',
     r"units.length: unknown unit \{'a': 1\}; valid"),
    ("integer beyond a float", "weight = 10.0", "weight = " + "9" * 400,
     r"joint 1 \(waist\): weight: 9999.*\.\.\. is too large for a float"),
    ("weight 1e308", "weight = 10.0", "weight = 1e308",
     r"joint 1 \(waist\): mass: 2.59008e\+305 is beyond 1e\+50 in magnitude"),
    ("inertia 1e308", "inertia = [0.230, 0.005, 0.230, 0.0, 0.0, 0.0]",
     "inertia = [1e308, 1e308, 1e308, 0.0, 0.0, 0.0]",
     r"joint 1 \(waist\): inertia: 1e\+308 is beyond 1e\+50 in magnitude"),
    ("c + d overflows", "d = [0.0, 5.0, 0.0]", "d = [0.0, 1.7e308, 0.0]",
     r"joint 1 \(waist\): b: must equal c \+ d|joint 1 \(waist\): d: 1.7e\+308 is beyond"),
    ("c 1e60", "c = [4.0, 0.0, 0.0]", "c = [4e60, 0.0, 0.0]",
     r"joint 2 \(slide\): c: 4e\+60 is beyond 1e\+50 in magnitude"),
    ("NUL in a joint name", 'name = "waist"', 'name = "wa\\u0000ist"',
     r"joint 1: name: control characters in 'wa\\x00ist'"),
    ("escape sequence in a name", 'name = "two-link"', 'name = "two\\u001b[2J\\nlink"',
     r"name: control characters in 'two\\x1b\[2J\\nlink'"),
    ("duplicate joint names", 'name = "slide"', 'name = "waist"',
     r"joint name 'waist' is used twice"),
    ("limits a string", "limits = [-2.0, 6.0]", 'limits = ["a", 6.0]',
     r"joint 2 \(slide\): limits: expected numbers, got \['a', 6.0\]"),
    ("negative damping", "weight = 10.0", "weight = 10.0\ndamping = -1.5",
     r"joint 1 \(waist\): damping: must be >= 0, got -1.5"),
    ("friction a string", "mass = 0.02", 'mass = 0.02\nfriction = "high"',
     r"joint 2 \(slide\): friction: expected a number, got 'high'"),
    ("armature inf", "weight = 10.0", "weight = 10.0\narmature = inf",
     r"joint 1 \(waist\): armature: NaN or inf"),
]


@pytest.mark.parametrize("what,old,new,message", BAD_INPUTS, ids=[b[0] for b in BAD_INPUTS])
def test_bad_input_names_file_joint_and_field(tmp_path, what, old, new, message):
    path = tmp_path / "bad_arm.toml"
    path.write_text(_bad(old, new))
    with pytest.raises(zrp.ModelError, match=message) as info:
        zrp.load(path)
    assert str(info.value).startswith(str(path)), "the message must name the file"
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("data, message", [
    ('name = "pum\xe9"\n'.encode("latin-1"), r"line 1: not UTF-8 text \(byte 0xe9"),
    (bytes(range(256)), r"line 2: not UTF-8 text \(byte 0x80"),
    (b"x = " + b"[" * 100_000 + b"]" * 100_000, "not valid TOML: arrays or tables nested too "
                                                 "deeply"),
])
def test_undecodable_or_deeply_nested_files_are_one_error(tmp_path, data, message):
    path = tmp_path / "bad.toml"
    path.write_bytes(data)
    with pytest.raises(zrp.ModelError, match=message) as info:
        zrp.load(path)
    assert str(info.value).startswith(f"{path}: ") and "\n" not in str(info.value)


def test_massless_links_and_one_sided_limits_round_trip(tmp_path):
    """What Arm accepts, the format writes and reads back: a zero mass, [-inf, 0.25]."""
    arm = zrp.loads(GOOD)
    arm = arm.replace(mass=np.array([1.0, 0.0]),
                      inertia=np.array([arm.inertia[0], np.zeros((3, 3))]),
                      limits=np.array([[-np.inf, 0.25], [-2.0, np.inf]]))
    zrp.dump(arm, tmp_path / "arm.toml")
    back = zrp.load(tmp_path / "arm.toml")
    assert back.isclose(arm, rtol=0.0)
    np.testing.assert_array_equal(back.limits, [[-np.inf, 0.25], [-2.0, np.inf]])
    assert back.mass[1] == 0.0


def test_passive_terms_round_trip_and_convert_units(tmp_path):
    """damping, friction and armature: optional [[joint]] keys in the file's units, written
    only where not zero, converted as efforts per rate and per acceleration of each joint."""
    arm = zrp.loads(GOOD)
    assert [list(getattr(arm, k)) for k in ("damping", "friction", "armature")] == [[0, 0]] * 3
    assert "damping" not in zrp.dumps(arm)
    arm = arm.replace(damping=[2.0, 0.5], friction=[0.0, 3.0], armature=[0.25, 0.0])
    zrp.dump(arm, tmp_path / "arm.toml")
    back = zrp.load(tmp_path / "arm.toml")
    assert back.isclose(arm, rtol=0.0) and not back.isclose(zrp.loads(GOOD))
    np.testing.assert_array_equal(back.damping, [2.0, 0.5])
    si = arm.to_si()
    inch, lbf = LENGTH_UNITS["in"], FORCE_UNITS["lbf"]
    # revolute: lbf in s/rad, lbf in, lbf in s^2; prismatic: lbf s/in, lbf, lbf s^2/in
    np.testing.assert_allclose(si.damping, [2.0 * lbf * inch, 0.5 * lbf / inch], rtol=1e-15)
    np.testing.assert_allclose(si.friction, [0.0, 3.0 * lbf], rtol=1e-15)
    np.testing.assert_allclose(si.armature, [0.25 * lbf * inch, 0.0], rtol=1e-15)
    assert si.to_units(arm.units).isclose(arm, rtol=1e-14)


def test_no_joints_and_missing_file(tmp_path):
    with pytest.raises(zrp.ModelError, match=r"expected one or more \[\[joint\]\] tables"):
        zrp.loads('name = "empty"')
    missing = tmp_path / "nope.toml"
    with pytest.raises(zrp.ModelError, match=re.escape(f"{missing}: cannot read")):
        zrp.load(missing)


def test_arm_constructor_validates_shapes_and_values():
    arm = zrp.loads(GOOD)
    with pytest.raises(zrp.ModelError, match=r"axes: expected shape \(n, 3\)"):
        arm.replace(axes=np.ones((2, 2)))
    with pytest.raises(zrp.ModelError, match=r"c: expected shape \(2, 3\)"):
        arm.replace(c=np.ones((3, 3)))
    with pytest.raises(zrp.ModelError, match=r"joint 2 \(slide\): axis: must be a unit vector"):
        arm.replace(axes=np.array([[0, 0, 1.0], [1.0, 1.0, 0]]))
    with pytest.raises(zrp.ModelError, match=r"mass: must be >= 0"):
        arm.replace(mass=np.array([1.0, -1.0]))
    with pytest.raises(zrp.ModelError, match=r"NaN or inf"):
        arm.replace(gravity=np.array([0, 0, np.nan]))
    # a massless link is allowed in code (vendor files have them), a negative-definite one not
    massless = arm.replace(mass=np.array([1.0, 0.0]),
                           inertia=np.array([arm.inertia[0], 0 * arm.inertia[1]]))
    assert massless.mass[1] == 0.0
    with pytest.raises(zrp.ModelError, match=r"not positive semi-definite"):
        arm.replace(inertia=-arm.inertia)


ARM_RULES = [
    # (field changes, message): Arm refuses what the file format refuses, whatever the source
    (dict(axes=np.zeros((0, 3)), c=np.zeros((0, 3)), d=np.zeros((0, 3)), mass=np.zeros(0),
          inertia=np.zeros((0, 3, 3)), prismatic=np.zeros(0, bool), distal=None, limits=None,
          joint_names=None), "an arm has at least one joint, got 0"),
    (dict(joint_names=("a", "a")), "joint name 'a' is used twice"),
    (dict(joint_names=("a", "b\x1b[2J")), r"joint 2: name: control characters in 'b\\x1b\[2J'"),
    (dict(joint_names=("a", "")), "joint 2: name: empty"),
    (dict(joint_names=("a", 3)), "joint 2: name: expected a string, got int 3"),
    (dict(name="x\ny"), r"name: control characters in 'x\\ny'"),
    (dict(link_names=("l", "l")), "link name 'l' is used twice"),
    (dict(link_names=("l", "")), "link 3: name: empty"),
    (dict(tip_link="tcp\x07"), r"tip_link: control characters in 'tcp\\x07'"),
    (dict(base_link=""), "base_link: empty"),
    (dict(limits=np.array([[1.0, -1.0], [0.0, 1.0]])), r"joint 1 \(waist\): limits: lower > upper"),
    (dict(prismatic=np.array(["no", "no"])), r"type: expected booleans, got \['no' 'no'\]"),
    (dict(prismatic=np.array([0.5, 1.0])), "type: expected booleans"),
    (dict(distal=np.array([True, True])),
     r"joint 1 \(waist\): collar: only prismatic joints have a collar"),
    (dict(mass=np.array([1e308, 1.0])), r"joint 1 \(waist\): mass: 1e\+308 is beyond 1e\+50"),
    (dict(inertia=np.full((2, 3, 3), 1e308)), r"joint 1 \(waist\): inertia: 1e\+308 is beyond"),
    (dict(gravity=np.array([0.0, 0.0, -1e60])), r"gravity: -1e\+60 is beyond 1e\+50"),
    (dict(limits=np.array([[-np.inf, 1e60], [0.0, 1.0]])), r"limits: 1e\+60 is beyond"),
    (dict(damping=np.array([0.0, -1.0])), r"joint 2 \(slide\): damping: must be >= 0, got -1.0"),
    (dict(friction=np.array([np.nan, 0.0])), r"joint 1 \(waist\): friction: NaN or inf"),
    (dict(armature=np.array([-0.1, 0.0])), r"joint 1 \(waist\): armature: must be >= 0"),
    (dict(armature=np.ones(3)), r"armature: expected shape \(2,\), got \(3,\)"),
]


@pytest.mark.parametrize("changes, message", ARM_RULES, ids=[m for _, m in ARM_RULES])
def test_arm_refuses_what_the_format_refuses(changes, message):
    arm = zrp.loads(GOOD)
    with pytest.raises(zrp.ModelError, match=message):
        arm.replace(**changes)


def test_arm_is_immutable():
    arm = zrp.loads(GOOD)
    with pytest.raises(ValueError):
        arm.c[0, 0] = 1.0
    with pytest.raises(AttributeError):
        arm.name = "other"  # type: ignore[misc]


def test_loads_is_quiet_for_physical_arms():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        zrp.loads(GOOD, strict=True)
