"""A URDF as the package takes it: a file path or the XML text itself, its numbers
checked before Pinocchio reads it, and the joints of its arm."""

from __future__ import annotations

import os
import site
import sys
import sysconfig
from pathlib import Path
from typing import Union

import pinocchio as pin

from .urdf_values import check_urdf_values


def example_robot_data_file(relative: str) -> Path:
    """Path of a file shipped by the ``example-robot-data`` package.

    ``relative`` is taken below ``cmeel.prefix/share/example-robot-data/robots`` in
    site-packages, e.g. ``"panda_description/urdf/panda.urdf"``. Raises
    FileNotFoundError if the package (or the file) is not installed.
    """
    roots = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages(),
             site.getusersitepackages(), *sys.path]
    for root in roots:
        candidate = Path(root) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / relative
        if candidate.is_file():
            return candidate
    raise FileNotFoundError(f"example-robot-data file {relative!r} not found in site-packages; "
                            "install it with `pip install example-robot-data`")


#: A URDF: a file path, or the XML text itself (as ROS holds it in ``robot_description``).
UrdfSource = Union[str, "os.PathLike[str]"]


def is_urdf_xml(source: UrdfSource) -> bool:
    """Whether ``source`` is URDF text rather than a path: a str that starts with '<'
    after whitespace or contains '<robot'."""
    return isinstance(source, str) and (source.lstrip().startswith("<") or "<robot" in source)


def urdf_text(source: UrdfSource) -> str:
    """The XML text of a URDF file or URDF text, its numbers checked
    (:func:`~modalbrake.urdf_values.check_urdf_values`)."""
    xml = str(source) if is_urdf_xml(source) else Path(source).read_text()
    check_urdf_values(xml)
    return xml


def urdf_model(source: UrdfSource) -> pin.Model:
    """The Pinocchio model of a URDF file or URDF text, its numbers checked first."""
    return pin.buildModelFromXML(urdf_text(source))


def arm_joints(model: pin.Model) -> list:
    """The 1-based joint numbers of ``model``'s arm: every joint whose name does not contain "finger"."""
    return [j for j in range(1, model.njoints) if "finger" not in model.names[j]]
