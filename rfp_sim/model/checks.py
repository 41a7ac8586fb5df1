"""What a user's MJCF must satisfy before it is composed (all three views read it alike).

Each check raises a :class:`~rfp_sim.errors.ModelError` subclass naming the file and the
element: malformed XML; a moving or massive body without an explicit ``<inertial>``; a joint
that is not a hinge; a missing EE site; a joint without exactly one torque ``<motor>``; a motor
with gear 0 or a torque range that excludes 0; a non-finite mass or inertia.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from rfp_sim.errors import (
    MissingInertialError,
    MissingSiteError,
    ModelError,
    ModelFileError,
    UnsupportedJointError,
)

os.environ.setdefault("MUJOCO_GL", "egl")  # dm_control imports a GL backend on import
from dm_control import mjcf

#: Most XML elements a model (with its ``<include>`` files) may have. An arm has about a
#: hundred; composing a model (dm_control's parse, MuJoCo's compiles, Pinocchio's build) takes
#: time in proportion to its elements, seconds per thousand, so a larger file is refused
#: before any of that starts.
MAX_MODEL_ELEMENTS = 5000


def check_xml(path: Path) -> None:
    """Well-formed XML of at most :data:`MAX_MODEL_ELEMENTS` elements; the count stops at the
    first element over the cap, so a huge file is refused after reading only its start."""
    count = _count_elements(path, 0)
    if count > MAX_MODEL_ELEMENTS:
        raise ModelFileError(
            f"{path} has more than {MAX_MODEL_ELEMENTS} XML elements; rfp-sim models one arm "
            "(about a hundred elements) and composing takes seconds per thousand: leave the "
            "scenery out of the model")


def _count_elements(path: Path, count: int) -> int:
    """``count`` plus the elements of ``path`` and of the files it includes, stopping once
    the total passes :data:`MAX_MODEL_ELEMENTS`."""
    try:
        for _, element in ET.iterparse(path, events=("start",)):
            count += 1
            if count > MAX_MODEL_ELEMENTS:
                return count
            included = element.get("file") if element.tag == "include" else None
            if included is not None and (path.parent / included).is_file():
                count = _count_elements(path.parent / included, count)
                if count > MAX_MODEL_ELEMENTS:
                    return count
    except ET.ParseError as e:
        raise ModelFileError(f"malformed XML in {path}: {e}") from e
    return count


def check_inertials(root: mjcf.RootElement, path: Path) -> None:
    compiler = root.compiler
    if compiler is not None and str(getattr(compiler, "inertiafromgeom", "")) == "true":
        raise ModelError(
            f"{path}: <compiler inertiafromgeom='true'> overrides the explicit <inertial> "
            "elements that Pinocchio reads; remove it"
        )
    for body in root.worldbody.find_all("body"):
        moving_or_massive = bool(body.joint) or bool(body.geom) or body.freejoint is not None
        if body.inertial is None and moving_or_massive:
            raise MissingInertialError(
                f"{path}: body {body.name or '(unnamed)'!r} has no explicit <inertial>; "
                "MuJoCo would infer its mass from geoms while Pinocchio takes 0. "
                "Add <inertial pos=... mass=... diaginertia=.../>"
            )


def check_compiled(model: mujoco.MjModel, path: Path, ee_site: str) -> None:
    names = {mujoco.mjtJoint.mjJNT_SLIDE: "slide", mujoco.mjtJoint.mjJNT_BALL: "ball",
             mujoco.mjtJoint.mjJNT_FREE: "free"}
    for j in range(model.njnt):
        jtype = int(model.jnt_type[j])
        if jtype != mujoco.mjtJoint.mjJNT_HINGE:
            raise UnsupportedJointError(
                f"{path}: joint {model.joint(j).name!r} is a {names.get(jtype, jtype)} joint; "
                "rfp-sim supports fixed-base arms with hinge joints only"
            )
    if model.njnt == 0:
        raise ModelError(f"{path}: the model has no joints")
    sites = [model.site(i).name for i in range(model.nsite)]
    if ee_site not in sites:
        raise MissingSiteError(
            f"{path}: no end-effector site {ee_site!r}; sites in the model: "
            f"{', '.join(s for s in sites if s) or '(none)'}"
        )
    for j in range(model.njnt):
        acts = [a for a in range(model.nu)
                if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
                and model.actuator_trnid[a, 0] == j]
        if len(acts) != 1:
            raise ModelError(
                f"{path}: joint {model.joint(j).name!r} needs exactly one <motor> actuator, "
                f"found {len(acts)}"
            )
        a = acts[0]
        if (model.actuator_dyntype[a] != mujoco.mjtDyn.mjDYN_NONE
                or model.actuator_biastype[a] != mujoco.mjtBias.mjBIAS_NONE
                or not model.actuator_ctrllimited[a]):
            raise ModelError(
                f"{path}: actuator {model.actuator(a).name!r} must be a torque <motor> with a "
                "ctrlrange (its ctrlrange times gear is the torque limit)"
            )
        check_torque_range(model, path, a)
    for b in range(model.nbody):
        values = np.concatenate([[model.body_mass[b]], model.body_inertia[b]])
        if not np.all(np.isfinite(values)):
            raise ModelError(
                f"{path}: body {model.body(b).name or b!r} has a non-finite mass or inertia "
                f"(mass {model.body_mass[b]:g} kg, diaginertia {model.body_inertia[b].tolist()})"
            )


def check_torque_range(model: mujoco.MjModel, path: Path, a: int) -> None:
    """The motor's gear is non-zero and its torque range [ctrlrange × gear] holds 0."""
    name = model.actuator(a).name or f"#{a}"
    gear = float(model.actuator_gear[a, 0])
    if not (np.isfinite(gear) and gear != 0.0):
        raise ModelError(f"{path}: actuator {name!r} has gear {gear:g}; a motor needs a "
                         "non-zero finite gear (its torque is ctrl × gear)")
    lo, hi = sorted(model.actuator_ctrlrange[a] * gear)
    if model.actuator_forcelimited[a]:
        lo, hi = max(lo, model.actuator_forcerange[a, 0]), min(hi, model.actuator_forcerange[a, 1])
    if not (np.isfinite(lo) and np.isfinite(hi) and lo <= 0.0 <= hi and lo < hi):
        raise ModelError(f"{path}: actuator {name!r} has torque range [{lo:g}, {hi:g}] N m; it "
                         "must be finite and hold 0 (zero torque must be admissible)")
