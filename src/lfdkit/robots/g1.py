"""The Unitree G1 (29 DoF): found on disk or downloaded once, its MJCF compiled with sole sites.

The model is BSD-3 (Unitree Robotics) and 19 MB of meshes, so lfdkit does not ship it. It is looked for,
in order, in the folder given (``load_robot("g1", model_dir=...)``, ``lfdkit --model-dir DIR``), in
``$LFDKIT_G1_DIR``, and in the cache that ``lfdkit robots fetch g1`` fills (``$XDG_CACHE_HOME`` or
``~/.cache``, then ``lfdkit/robots/unitree_g1``) from GMR's assets at a fixed commit. The folder holds
``g1_mocap_29dof.xml`` with its ``meshes/`` and, for the joint speed limits the MJCF lacks,
``g1_custom_collision_29dof.urdf``.

Soles: the MJCF has no sole frame, so a site is added on each ``*_ankle_roll_link`` at the middle of the
foot's four contact spheres, at their bottom (the point that stands on the floor).
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco

from lfdkit.errors import DownloadError, FormatError, InvalidArgument

__all__ = ["G1_XML", "G1_URDF", "G1_ENV", "G1_BASE_URL", "g1_cache_dir", "find_g1", "fetch_g1", "g1_model",
           "g1_velocity_limits"]  # fmt: skip

G1_XML = "g1_mocap_29dof.xml"
G1_URDF = "g1_custom_collision_29dof.urdf"
G1_ENV = "LFDKIT_G1_DIR"
G1_COMMIT = "4f9e8b7b8b471c9d8b4cb0119f6dca886868b3dd"
G1_BASE_URL = f"https://raw.githubusercontent.com/YanjieZe/GMR/{G1_COMMIT}/assets/unitree_g1"


def g1_cache_dir() -> Path:
    """Where ``lfdkit robots fetch g1`` puts the model."""
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "lfdkit" / "robots" / "unitree_g1"


def find_g1(model_dir: str | Path | None = None) -> Path:
    """The folder holding the G1's MJCF: ``model_dir``, else ``$LFDKIT_G1_DIR``, else the cache."""
    tried = []
    for label, d in (("--model-dir", model_dir), (f"${G1_ENV}", os.environ.get(G1_ENV)), ("the cache", g1_cache_dir())):
        if d is None or d == "":
            continue
        p = Path(d)
        if (p / G1_XML).is_file():
            return p
        tried.append(f"{label} {p}")
    raise InvalidArgument(
        f"the Unitree G1 model ({G1_XML} and its meshes) is not here ({'; '.join(tried) or 'nowhere given'}): "
        f"run `lfdkit robots fetch g1` (needs the internet), or point {G1_ENV} or --model-dir at a folder holding it"
    )


def g1_velocity_limits(urdf: Path) -> dict[str, float]:
    """Joint speed limits (rad/s) from the URDF's ``<limit velocity=...>``."""
    try:
        root = ET.parse(urdf).getroot()
    except (ET.ParseError, OSError) as e:
        raise FormatError(f"{urdf}: not a readable URDF ({e})") from None
    out = {}
    for j in root.iter("joint"):
        lim = j.find("limit")
        if lim is not None and lim.get("velocity") is not None:
            out[str(j.get("name"))] = float(lim.get("velocity"))
    return out


def g1_model(folder: Path) -> mujoco.MjModel:
    """The G1's MJCF in ``folder`` compiled with ``left_sole`` / ``right_sole`` sites."""
    xml = Path(folder) / G1_XML
    try:
        plain = mujoco.MjModel.from_xml_path(str(xml))
        spec = mujoco.MjSpec.from_file(str(xml))
    except ValueError as e:
        raise FormatError(f"{xml}: MuJoCo could not compile the G1 model: {' '.join(str(e).split())}") from None
    for side in ("left", "right"):
        b = plain.body(f"{side}_ankle_roll_link").id
        balls = [g for g in range(plain.ngeom) if plain.geom_bodyid[g] == b and plain.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE]
        if not balls:
            raise FormatError(f"{xml}: {side}_ankle_roll_link has no contact spheres to place its sole at")
        pos = plain.geom_pos[balls].mean(axis=0)
        pos[2] = min(plain.geom_pos[g][2] - plain.geom_size[g][0] for g in balls)
        spec.body(f"{side}_ankle_roll_link").add_site(name=f"{side}_sole", pos=pos.tolist(), size=[0.01, 0.01, 0.01])
    return spec.compile()


def fetch_g1(dest: str | Path | None = None, *, base_url: str = G1_BASE_URL, progress: bool = True,
             timeout: float = 60.0) -> Path:  # fmt: skip
    """Download the G1 (MJCF, the meshes it names, URDF, licence) into ``dest`` (default the cache) and
    check that it compiles; returns the folder. Files already present are kept."""
    from lfdkit.datasets.cmu import _fetch

    dest = Path(dest) if dest is not None else g1_cache_dir()
    (dest / "meshes").mkdir(parents=True, exist_ok=True)
    for name in (G1_XML, G1_URDF, "LICENSE"):
        if not (dest / name).exists():
            _fetch(f"{base_url}/{name}", dest / name, progress, timeout)
    try:
        root = ET.parse(dest / G1_XML).getroot()
    except ET.ParseError as e:
        (dest / G1_XML).unlink(missing_ok=True)
        raise DownloadError(f"{base_url}/{G1_XML}: not an MJCF file ({e})") from None
    meshdir = next((c.get("meshdir") for c in root.iter("compiler") if c.get("meshdir")), "meshes")
    for mesh in root.iter("mesh"):
        f = mesh.get("file")
        if f and not (dest / meshdir / f).exists():
            _fetch(f"{base_url}/{meshdir}/{f}", dest / meshdir / f, progress, timeout)
    try:
        g1_model(dest)
    except FormatError as e:
        raise DownloadError(f"the downloaded G1 model does not compile: {e}") from None
    return dest
