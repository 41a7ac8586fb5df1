"""Finding, validating and composing MJCF robot models.

One MJCF is the single source of truth. This module resolves a robot name or path, checks that
the model is something all three views (MuJoCo, Pinocchio, adam) read the same way, and composes
it with the scene parts of :mod:`rfp_sim.model.scene` using ``dm_control.mjcf``. MuJoCo and
dm_control are imported when a model is composed, so that naming models (``DEFAULT_ROBOT``,
:func:`bundled_robots`) costs no more than NumPy — the command line builds its parsers from them.
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rfp_sim.errors import ModelError, ModelFileError, UnknownRobotError
from rfp_sim.model.scene import Payload, Whiteboard, add_payload, add_whiteboard
from rfp_sim.model.variants import ModelVariant, bundled_variant, package_names, variant_names

if TYPE_CHECKING:
    import mujoco
    from dm_control import mjcf

DEFAULT_ROBOT = "kuka_lwr4"
EE_FRAME_BODY = "rfp_ee_frame"


def bundled_robots() -> list[str]:
    """Names of the models shipped in the ``mjcf`` package: its MJCF files and their variants
    (:mod:`rfp_sim.model.variants`)."""
    return sorted(package_names(".xml") + variant_names())


def model_source(robot: str | os.PathLike[str]) -> str:
    """How a plan names its model: the bundled name, or the absolute path of the MJCF file."""
    text = str(robot)
    return text if text in bundled_robots() else str(resolve_model_path(robot).resolve())


def resolve_model_path(robot: str | os.PathLike[str]) -> Path:
    """Path of a bundled model by name, or of a user's MJCF file.

    A bundled variant resolves to the MJCF of its base (the file its model is built on).
    Raises :class:`UnknownRobotError` for a name that is neither bundled nor an existing file,
    and :class:`ModelFileError` for a path that does not exist.
    """
    text = str(robot)
    variant = bundled_variant(text)
    if variant is not None:
        text = variant.base
    if text in bundled_robots():
        return Path(str(resources.files("rfp_sim.mjcf").joinpath(f"{text}.xml")))
    looks_like_path = text.endswith(".xml") or os.sep in text or "/" in text
    path = Path(text).expanduser()
    if path.is_file():
        return path
    if path.is_dir():
        raise ModelFileError(f"{text} is a folder, not an MJCF file")
    if looks_like_path:
        raise ModelFileError(f"model file not found: {text}")
    raise UnknownRobotError(
        f"unknown robot {text!r}; bundled: {', '.join(bundled_robots())} "
        "(or give the path of an MJCF file)"
    )


@dataclass(frozen=True)
class ComposedModel:
    """A validated robot composed with its scene parts, as MJCF text and a compiled model."""

    name: str  # the robot's model name, also the dm_control namespace prefix
    xml: str
    mj_model: mujoco.MjModel
    prefix: str  # "name/" as dm_control writes it
    ee_site: str  # full (prefixed) site name
    ee_frame_body: str  # full (prefixed) name of a body whose origin is the EE point
    joint_names: tuple[str, ...]  # names as written in the robot's own MJCF
    v_max: np.ndarray  # (n,) [rad/s]; inf where the MJCF gives none
    task_axes: tuple[int, ...]  # world axes of the task space, (0, 1, 2) or e.g. (0, 2)
    whiteboard: Whiteboard | None  # the board in the scene (None for a 2-D task space)
    source: str = ""  # the bundled name, or the absolute path of the user's MJCF
    sha256: str = ""  # content hash of the composed model: MJCF text and assets

    @staticmethod
    def content_hash(xml: str, assets: dict[str, bytes]) -> str:
        """SHA-256 of the composed MJCF and its assets (sorted by name): robot, payload, scene."""
        digest = hashlib.sha256(xml.encode())
        for name in sorted(assets):
            digest.update(name.encode() + b"\0" + assets[name])
        return digest.hexdigest()


#: Element kinds a model may hold thousands of without names (static scenery).
_NAMED_KINDS = ("body", "geom", "site", "camera", "light")


def _name_unnamed(root: mjcf.RootElement) -> None:
    """Name each unnamed body/geom/site/camera/light ``unnamed_<kind>_<i>``, in one pass.

    dm_control would give each the same kind of name while writing the XML, but finds the
    index of each by scanning all its siblings: quadratic in their number (thousands of static
    bodies took minutes). A name the user already took is left to dm_control.
    """
    for kind in _NAMED_KINDS:
        elements = root.find_all(kind)
        taken = {e.name for e in elements if e.name is not None}
        for i, element in enumerate(elements):
            name = f"unnamed_{kind}_{i}"
            if element.name is None and name not in taken:
                element.name = name


def _custom_numeric(root: mjcf.RootElement, name: str) -> np.ndarray | None:
    if root.custom is None:
        return None
    for numeric in root.custom.numeric:
        if numeric.name == name:
            return np.asarray(numeric.data, dtype=float)
    return None


def _ee_frame_body(root: mjcf.RootElement, site: mjcf.Element) -> str:
    """A body whose origin is the EE point, adding a massless one if the site is offset."""
    pos = np.zeros(3) if site.pos is None else np.asarray(site.pos, dtype=float)
    rotated = any(getattr(site, k) is not None for k in ("quat", "euler", "axisangle",
                                                        "xyaxes", "zaxis"))
    parent = site.parent
    if parent is not root.worldbody and not rotated and np.allclose(pos, 0.0):
        return parent.name
    frame = parent.add("body", name=EE_FRAME_BODY, pos=pos.tolist())
    for key in ("quat", "euler", "axisangle", "xyaxes", "zaxis"):
        if getattr(site, key) is not None:
            setattr(frame, key, getattr(site, key))
    return EE_FRAME_BODY


def _one_line(error: Exception) -> str:
    """MuJoCo's multi-line compiler message as one line, its lines joined by "; "."""
    return "; ".join(line.strip() for line in str(error).splitlines() if line.strip())


def compose(
    robot: str | os.PathLike[str] = DEFAULT_ROBOT,
    *,
    ee_site: str = "ee",
    payload: Payload | None = None,
    whiteboard: Whiteboard | None = None,
) -> ComposedModel:
    """Validate a robot's MJCF and compose it with a payload and a whiteboard.

    The robot is attached under the scene's worldbody, which wraps it in a fixed base body (adam
    drops the joint of a jointed body placed directly under ``<worldbody>``). The whiteboard is
    added only for a 3-D task space; ``ComposedModel.whiteboard`` says which one was.
    """
    variant = bundled_variant(str(robot))
    path = resolve_model_path(robot if variant is None else variant.base)
    # what error messages name: the file, or the variant and the files it is made of
    where = path if variant is None else Path(f"{variant.name} ({path.name} with "
                                              f"{variant.path.name})")
    raw, root = _checked_robot(path, where, ee_site, variant)
    v_max, task_axes = _robot_numerics(root, raw.njnt, path)
    if len(task_axes) != 3:
        whiteboard = None  # the whiteboard task needs a 3-D task space
    frame_body = _ee_frame_body(root, root.find("site", ee_site))
    if payload is not None:
        add_payload(root.find("body", frame_body), payload)
    xml, assets, model = _compile_scene(root, raw, whiteboard, where)
    prefix = f"{root.model}/"
    return ComposedModel(
        name=root.model, xml=xml, mj_model=model, prefix=prefix, ee_site=prefix + ee_site,
        ee_frame_body=prefix + frame_body,
        joint_names=tuple(raw.joint(j).name for j in range(raw.njnt)), v_max=v_max,
        task_axes=task_axes, whiteboard=whiteboard, source=model_source(robot),
        sha256=ComposedModel.content_hash(xml, assets),
    )


def _checked_robot(path: Path, where: Path, ee_site: str,
                   variant: ModelVariant | None) -> tuple[Any, Any]:
    """The robot's MJCF checked (:mod:`rfp_sim.model.checks`), compiled by MuJoCo and parsed
    by dm_control (with the variant's inertials applied, every body named and the model named
    after the file when it has no name): ``(MjModel, mjcf.RootElement)``."""
    import mujoco

    os.environ.setdefault("MUJOCO_GL", "egl")  # dm_control imports a GL backend on import
    from dm_control import mjcf

    from rfp_sim.model.checks import check_compiled, check_inertials, check_xml

    check_xml(path)
    try:
        raw = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as e:
        raise ModelFileError(f"MuJoCo cannot compile {path}: {_one_line(e)}") from e
    check_compiled(raw, where, ee_site)
    try:
        root = mjcf.from_path(str(path))
    except (ValueError, KeyError, AttributeError, TypeError) as e:  # dm_control schema errors
        raise ModelFileError(f"dm_control cannot parse {path}: {e}") from e
    if variant is not None:
        variant.apply(root)
    check_inertials(root, where)
    _name_unnamed(root)
    root.model = root.model or path.stem
    return raw, root


def _robot_numerics(root: Any, njnt: int, path: Path) -> tuple[np.ndarray, tuple[int, ...]]:
    """The MJCF's custom numerics: joint speed limits ``v_max`` [rad/s] (njnt,) (inf when
    absent) and the task axes (default x, y, z)."""
    v_max = _custom_numeric(root, "v_max")
    if v_max is None:
        v_max = np.full(njnt, np.inf)
    elif v_max.shape != (njnt,) or np.any(v_max <= 0):
        raise ModelError(f"{path}: custom numeric 'v_max' must hold {njnt} positive values")
    axes = _custom_numeric(root, "task_axes")
    task_axes = (0, 1, 2) if axes is None else tuple(int(a) for a in axes)
    if not (len(task_axes) in (2, 3) and set(task_axes) <= {0, 1, 2}):
        raise ModelError(f"{path}: custom numeric 'task_axes' must name 2 or 3 of 0, 1, 2")
    return v_max, task_axes


def _compile_scene(root: Any, raw: Any, whiteboard: Whiteboard | None,
                   where: Path) -> tuple[str, dict[str, bytes], Any]:
    """The scene: the robot attached under a world with its timestep and gravity and the
    whiteboard; ``(xml, assets, MjModel)``."""
    import mujoco
    from dm_control import mjcf

    scene = mjcf.RootElement(model="rfp_scene")
    scene.option.timestep = raw.opt.timestep
    scene.option.gravity = raw.opt.gravity.tolist()
    scene.compiler.angle = "radian"
    if whiteboard is not None:
        add_whiteboard(scene.worldbody, whiteboard)
    scene.attach(root)
    xml = scene.to_xml_string()
    assets = scene.get_assets()
    try:
        model = mujoco.MjModel.from_xml_string(xml, assets)
    except ValueError as e:
        raise ModelFileError(f"the composed model of {where} does not compile: "
                             f"{_one_line(e)}") from e
    return xml, assets, model
