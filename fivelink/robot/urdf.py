"""URDF files in, Pinocchio models out: the shipped files, and the checks that run
before Pinocchio sees a file (Pinocchio's parser accepts a mass of "heavy" or -5, a
non-symmetric inertia or a NaN origin with at most a message on stderr)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from ..errors import ModelError

__all__ = ["ROBOT_URDF_TYPES", "shipped_urdf", "load_urdf", "transmissions"]

ROBOT_URDF_TYPES = ("revolute", "continuous", "prismatic", "fixed")
"""URDF joint types of the planar robots here (the symbolic layer takes more: floating,
planar; the walker and the cart-pole need nq = nv and no floating base)"""


def shipped_urdf(name: str) -> Path:
    """Path of a URDF shipped inside the package (``five_link_walker.urdf``, ...)."""
    root = resources.files("fivelink") / "urdf"
    available = sorted(p.name for p in root.iterdir() if p.name.endswith(".urdf"))
    if name not in available:
        raise ModelError(f"no shipped URDF {name!r}; shipped: {', '.join(available)}")
    return Path(str(root / name))


def load_urdf(path: str | Path) -> tuple[pin.Model, ET.Element]:
    """Read a URDF: check the file, the XML and the joint types, then build the
    Pinocchio model. Returns (model, XML root)."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"URDF file not found: '{path}'")
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as err:
        raise ModelError(f"malformed URDF '{path}': {err}") from None
    if root.tag != "robot":
        raise ModelError(f"'{path}' is not a URDF: root element <{root.tag}>, expected <robot>")
    for joint in root.iter("joint"):
        if joint.get("type") is None:  # <joint> inside <transmission> has no type
            continue
        jtype = joint.get("type")
        if jtype not in ROBOT_URDF_TYPES:
            raise ModelError(
                f"joint {joint.get('name')!r} in '{path}' has type {jtype!r}; "
                f"supported joint types: {', '.join(ROBOT_URDF_TYPES)}"
            )
    _check_vectors(root, path)
    for link in root.iter("link"):
        _check_inertial(link, path)
    try:
        model = pin.buildModelFromUrdf(str(path))
    except Exception as err:  # Pinocchio raises plain RuntimeError / ValueError
        raise ModelError(f"Pinocchio could not build a model from '{path}': {err}") from None
    return model, root


_INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")


def _number(element: ET.Element, key: str, what: str, path: Path) -> float:
    text = element.get(key)
    return _finite(text, f"{what} in '{path}' has {key}={text!r}")


def _finite(text, where: str) -> float:
    """The number a URDF attribute's text reads as; ModelError starting with `where`."""
    try:
        value = float(text)
    except (TypeError, ValueError):
        value = float("nan")
    if not np.isfinite(value):
        raise ModelError(f"{where}; it must be a finite number")
    return value


_VECTORS = {"origin": ("xyz", "rpy"), "axis": ("xyz",)}
_LIMITS = ("lower", "upper", "effort", "velocity")


def _check_vectors(root: ET.Element, path: Path) -> None:
    """Every origin, axis and joint limit is made of finite numbers (Pinocchio's parser
    would drop a bad one with a message and use a default)."""
    parents = {child: parent for parent in root.iter() for child in parent}
    for tag, keys in _VECTORS.items():
        for element in root.iter(tag):
            owner = parents.get(element)
            what = (
                f"the <{tag}> of <{owner.tag} name={owner.get('name')!r}>"
                if owner is not None
                else f"an <{tag}>"
            )
            parent_link = parents.get(owner)
            if owner is not None and owner.get("name") is None and parent_link is not None:
                what = f"the <{tag}> in <{owner.tag}> of {parent_link.get('name')!r}"
            for key in keys:
                text = element.get(key)
                if text is None:
                    continue
                parts = text.split()
                ok = len(parts) == 3 and all(_is_finite(v) for v in parts)
                if not ok:
                    raise ModelError(
                        f"{what} in '{path}' has {key}={text!r}; it must be three finite numbers"
                    )
    for limit in root.iter("limit"):
        owner = parents.get(limit)
        for key in _LIMITS:
            if limit.get(key) is not None:
                name = owner.get("name") if owner is not None else "?"
                _number(limit, key, f"the <limit> of joint {name!r}", path)


def _is_finite(text: str) -> bool:
    try:
        return bool(np.isfinite(float(text)))
    except ValueError:
        return False


def _check_inertial(link: ET.Element, path: Path) -> None:
    """Every inertial value is a finite number, the mass > 0, the inertia symmetric
    positive semidefinite and, for a body that is not planar, within the triangle
    inequality (Pinocchio's parser would drop a bad value with a message and go on)."""
    inertial = link.find("inertial")
    if inertial is None:
        return
    what = f"link {link.get('name')!r}"
    mass = inertial.find("mass")
    if mass is None:
        raise ModelError(f"{what} in '{path}' has an <inertial> without <mass>")
    if _number(mass, "value", f"the <mass> of {what}", path) <= 0:
        raise ModelError(f"{what} in '{path}' has mass {mass.get('value')}; it must be > 0 [kg]")
    inertia = inertial.find("inertia")
    if inertia is None:
        return
    ixx, ixy, ixz, iyy, iyz, izz = (
        _number(inertia, k, f"the <inertia> of {what}", path) for k in _INERTIA_KEYS
    )
    moments = np.linalg.eigvalsh(np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
    scale = max(1.0, float(np.max(np.abs(moments))))
    if moments[0] < -1e-12 * scale:
        raise ModelError(
            f"{what} in '{path}' has an inertia with principal moment {moments[0]:g} < 0 "
            f"[kg m^2]; an inertia is positive semidefinite"
        )
    planar = np.sum(np.abs(moments) <= 1e-12 * scale) >= 2  # only one moment given
    if not planar and moments[0] + moments[1] < moments[2] * (1 - 1e-9):
        raise ModelError(
            f"{what} in '{path}' has principal moments {np.round(moments, 6).tolist()} "
            f"[kg m^2] that break the triangle inequality (I1 + I2 >= I3 for any body)"
        )


def transmissions(root: ET.Element) -> dict[str, tuple[float, float]]:
    """joint name -> (gear reduction, rotor inertia [kg m^2]) from <transmission>: the
    reduction finite and > 0, the rotor inertia finite and >= 0."""
    out = {}
    for tr in root.iter("transmission"):
        joint = tr.find("joint")
        actuator = tr.find("actuator")
        if joint is None or actuator is None:
            continue
        red = actuator.findtext("mechanicalReduction", default="1")
        rotor = actuator.findtext("rotorInertia", default="0")
        what = f"transmission {tr.get('name')!r}"
        reduction, inertia = (
            _value(red, what, "mechanicalReduction"),
            _value(rotor, what, "rotorInertia"),
        )
        if reduction <= 0:
            raise ModelError(f"{what}: mechanicalReduction {red!r}; it must be > 0")
        if inertia < 0:
            raise ModelError(f"{what}: rotorInertia {rotor!r}; it must be >= 0 [kg m^2]")
        out[joint.get("name")] = (reduction, inertia)
    return out


def _value(text: str, what: str, key: str) -> float:
    return _finite(text, f"{what}: {key} {text!r}")
