"""Bundled model variants: a bundled MJCF with other link inertials, without a second copy.

A variant is a TOML file in the ``mjcf`` package, ``<name>.toml``, that names its ``base`` (a
bundled ``.xml``) and gives, per body, the ``<inertial>`` that replaces the base's::

    base = "kuka_lwr4"
    summary = "one line for `rfp-sim robots`"

    [inertial.link1]
    pos = [0.0, 0.0233, 0.110]                 # centre of mass in the body frame [m]
    mass = 2.303                               # [kg]
    fullinertia = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]  # about the centre of mass, body axes [kg m²]

Everything else — kinematics, limits, actuators, the EE site — is the base's, so a variant
differs from its base only in mass distribution, and the file says where its numbers come from.
:func:`rfp_sim.model.compose.compose` applies the variant to the base's ``dm_control.mjcf`` tree
before it validates and composes the model, under the variant's own model name.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING

from rfp_sim.errors import ModelFileError

if TYPE_CHECKING:
    from dm_control import mjcf

SUFFIX = ".toml"


@dataclass(frozen=True)
class Inertial:
    """One body's inertial: centre of mass [m], mass [kg], inertia about the COM [kg m²]."""

    pos: tuple[float, float, float]
    mass_kg: float
    fullinertia: tuple[float, float, float, float, float, float]  # Ixx Iyy Izz Ixy Ixz Iyz


@dataclass(frozen=True)
class ModelVariant:
    """A bundled MJCF (``base``) with the inertials of some of its bodies replaced."""

    name: str
    base: str
    summary: str
    inertials: dict[str, Inertial]
    path: Path

    def apply(self, root: mjcf.RootElement) -> None:
        """Replace the named bodies' ``<inertial>`` in the base's tree and rename the model."""
        bodies = [b.name for b in root.find_all("body") if b.name]
        for body_name, inertial in self.inertials.items():
            body = root.find("body", body_name)
            if body is None:
                raise ModelFileError(
                    f"{self.path}: body {body_name!r} is not in {self.base}; its bodies: "
                    f"{', '.join(bodies)}")
            if body.inertial is not None:
                body.inertial.remove()
            body.add("inertial", pos=list(inertial.pos), mass=inertial.mass_kg,
                     fullinertia=list(inertial.fullinertia))
        root.model = self.name


def package_names(suffix: str) -> list[str]:
    """Stems of the files ending in ``suffix`` in the ``mjcf`` package, sorted."""
    files = resources.files("rfp_sim.mjcf")
    return sorted(p.name[: -len(suffix)] for p in files.iterdir() if p.name.endswith(suffix))


def variant_names() -> list[str]:
    """Names of the variants shipped in the ``mjcf`` package."""
    return package_names(SUFFIX)


def bundled_variant(name: str) -> ModelVariant | None:
    """The bundled variant ``name``, or None if ``name`` is not one."""
    return load_variant(name) if name in variant_names() else None


def _numbers(value: object, count: int, where: str) -> tuple[float, ...]:
    ok = isinstance(value, list) and len(value) == count and all(
        isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        for v in value)
    if not ok:
        raise ModelFileError(f"{where} must be a list of {count} finite numbers, got {value!r}")
    assert isinstance(value, list)
    return tuple(float(v) for v in value)


def _inertial(table: object, where: str) -> Inertial:
    if not isinstance(table, dict) or set(table) != {"pos", "mass", "fullinertia"}:
        raise ModelFileError(f"{where} must hold exactly pos, mass and fullinertia")
    (mass,) = _numbers([table["mass"]], 1, f"{where}.mass")
    if mass <= 0:
        raise ModelFileError(f"{where}.mass must be positive, got {mass}")
    pos = _numbers(table["pos"], 3, f"{where}.pos")
    full = _numbers(table["fullinertia"], 6, f"{where}.fullinertia")
    return Inertial(pos=(pos[0], pos[1], pos[2]), mass_kg=mass,
                    fullinertia=(full[0], full[1], full[2], full[3], full[4], full[5]))


def load_variant(name: str) -> ModelVariant:
    """The bundled variant ``name`` (raises :class:`ModelFileError` if its file is malformed)."""
    return read_variant(Path(str(resources.files("rfp_sim.mjcf").joinpath(f"{name}{SUFFIX}"))))


def read_variant(path: Path) -> ModelVariant:
    """Read and check a variant file; its name is the file's stem."""
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ModelFileError(f"{path}: not a readable TOML file ({e})") from e
    base, summary, tables = data.get("base"), data.get("summary", ""), data.get("inertial")
    bases = package_names(".xml")
    if base not in bases:
        raise ModelFileError(f"{path}: base {base!r} is not a bundled MJCF; bundled: "
                             f"{', '.join(bases)}")
    if not isinstance(tables, dict) or not tables:
        raise ModelFileError(f"{path}: no [inertial.BODY] tables")
    inertials = {body: _inertial(t, f"{path}: inertial.{body}") for body, t in tables.items()}
    return ModelVariant(name=path.stem, base=str(base), summary=str(summary), inertials=inertials,
                        path=path)
