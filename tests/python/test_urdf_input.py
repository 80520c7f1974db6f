"""URDF input: a path or the XML text itself, and every number checked before Pinocchio reads it."""

import re
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from modalbrake import InvalidInputError, Limits, Robot
from modalbrake.urdf_source import example_robot_data_file, is_urdf_xml

PANDA_URDF = example_robot_data_file("panda_description/urdf/panda.urdf")


def panda_xml() -> str:
    return PANDA_URDF.read_text()


def with_attribute(owner_tag: str, owner: str, path: str, attribute: str, text: str) -> str:
    """The Panda URDF with ``attribute`` of ``<path>`` in ``<owner_tag name=owner>`` set to ``text``."""
    root = ET.fromstring(panda_xml())
    element = next(o for o in root.iter(owner_tag) if o.get("name") == owner).find(path)
    element.set(attribute, text)
    return ET.tostring(root, encoding="unicode")


def test_xml_text_loads_the_same_robot_as_the_file(rng):
    from_file = Robot.from_urdf(PANDA_URDF, limits=Limits.panda())
    from_text = Robot.from_urdf(panda_xml(), limits=Limits.panda())
    from_indented = Robot.from_urdf("\n   " + panda_xml().split("?>", 1)[1], limits=Limits.panda())
    assert from_text.joint_names == from_file.joint_names == from_indented.joint_names
    assert from_text.name == from_file.name == "panda"
    for _ in range(20):
        q = rng.uniform(from_file.limits.q_min, from_file.limits.q_max)
        dq = rng.uniform(-from_file.limits.dq_max, from_file.limits.dq_max)
        np.testing.assert_array_equal(from_text.mass_matrix(q), from_file.mass_matrix(q))
        np.testing.assert_array_equal(from_indented.nonlinear_effects(q, dq), from_file.nonlinear_effects(q, dq))


def test_xml_text_is_told_from_a_path():
    assert is_urdf_xml("  \n<robot name='a'/>")
    assert is_urdf_xml("<?xml version='1.0'?><robot name='a'/>")
    assert is_urdf_xml("<!-- generated --><robot name='a'/>")
    assert not is_urdf_xml(str(PANDA_URDF))
    assert not is_urdf_xml(PANDA_URDF)


def test_a_missing_file_is_reported_as_missing(tmp_path):
    with pytest.raises(FileNotFoundError):
        Robot.from_urdf(tmp_path / "absent.urdf", limits=Limits.panda())


BAD_TEXTS = ["inf", "nan", "abc", "", "-inf", "1e999", "1_0", "0x3", "3.0abc"]
PLACES = [
    ("link", "panda_link3", "inertial/mass", "value", "mass.value"),
    ("link", "panda_link2", "inertial/inertia", "ixx", "inertia.ixx"),
    ("link", "panda_link5", "inertial/inertia", "iyz", "inertia.iyz"),
    ("link", "panda_link4", "inertial/inertia", "izz", "inertia.izz"),
    ("link", "panda_link1", "inertial/origin", "xyz", "origin.xyz"),
    ("joint", "panda_joint2", "limit", "lower", "limit.lower"),
    ("joint", "panda_joint4", "limit", "upper", "limit.upper"),
    ("joint", "panda_joint5", "limit", "velocity", "limit.velocity"),
    ("joint", "panda_joint1", "limit", "effort", "limit.effort"),
    ("joint", "panda_joint3", "origin", "xyz", "origin.xyz"),
]


@pytest.mark.parametrize("text", BAD_TEXTS)
@pytest.mark.parametrize("owner_tag, owner, path, attribute, field", PLACES)
def test_a_number_that_is_not_finite_is_refused_naming_where(owner_tag, owner, path, attribute, field, text):
    if path.endswith("origin") or path == "axis":
        text = f"0 {text} 0"  # one bad number of three
    bad = with_attribute(owner_tag, owner, path, attribute, text)
    with pytest.raises(InvalidInputError, match=re.escape(f"URDF {owner_tag} '{owner}'")) as info:
        Robot.from_urdf(bad, limits=Limits.panda())
    assert f"{attribute}={text!r}" in str(info.value)
    assert info.value.field == field


def test_a_vector_with_too_few_numbers_is_refused():
    bad = with_attribute("link", "panda_link6", "inertial/origin", "rpy", "0 0")
    with pytest.raises(InvalidInputError, match=re.escape("URDF link 'panda_link6': <inertial/origin> rpy='0 0' "
                                                          "must be 3 finite numbers")):
        Robot.from_urdf(bad, limits=Limits.panda())


def test_a_bad_number_in_a_file_is_refused_too(tmp_path):
    path = tmp_path / "panda.urdf"
    path.write_text(with_attribute("link", "panda_link7", "inertial/mass", "value", "nan"))
    with pytest.raises(InvalidInputError, match=re.escape("URDF link 'panda_link7': <inertial/mass> value='nan'")):
        Robot.from_urdf(path, limits=Limits.panda())


def test_written_decimals_in_every_form_are_taken(rng):
    plain = with_attribute("link", "panda_link3", "inertial/mass", "value", "3.0")
    forms = with_attribute("link", "panda_link3", "inertial/mass", "value", "+3.e+00")
    a, b = Robot.from_urdf(plain, limits=Limits.panda()), Robot.from_urdf(forms, limits=Limits.panda())
    q = rng.uniform(a.limits.q_min, a.limits.q_max)
    np.testing.assert_array_equal(a.mass_matrix(q), b.mass_matrix(q))
    assert not np.array_equal(a.mass_matrix(q), Robot.panda().mass_matrix(q))  # the mass did change


def test_a_number_with_text_around_it_is_refused():
    # urdfdom drops the whole inertial of a mass "3.0 " and plans the link massless.
    bad = with_attribute("link", "panda_link3", "inertial/mass", "value", "3.0 ")
    with pytest.raises(InvalidInputError, match=re.escape("<inertial/mass> value='3.0 ' must be a finite number")):
        Robot.from_urdf(bad, limits=Limits.panda())


def test_malformed_xml_is_refused():
    with pytest.raises(InvalidInputError, match="URDF is not well-formed XML"):
        Robot.from_urdf("<robot name='a'><link name='b'></robot>", limits=Limits.panda())
