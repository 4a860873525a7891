"""Where the bundled characters live, and how a name becomes a model folder.

A character is a folder ``<name>/`` holding ``<name>.xml``, ``scene.xml``,
``task.toml`` and ``README.md`` (menagerie style). The bundled ones ship inside
the wheel as ``sim2real/_models``; in a source checkout they are the top-level
``models/`` folder.
"""

from __future__ import annotations

from pathlib import Path

from sim2real.errors import ConfigError

_PACKAGE_DIR = Path(__file__).resolve().parent


def models_root() -> Path:
    """The folder holding the bundled character folders."""
    installed = _PACKAGE_DIR / "_models"
    if installed.is_dir():
        return installed
    checkout = _PACKAGE_DIR.parent / "models"
    if checkout.is_dir():
        return checkout
    raise ConfigError(
        f"no bundled models found (looked in {installed} and {checkout}); "
        "reinstall sim2real with `pip install .` from a full checkout"
    )


def available_characters() -> list[str]:
    """Names of the bundled characters, sorted."""
    root = models_root()
    return sorted(p.name for p in root.iterdir() if (p / "task.toml").is_file())


def character_dir(name_or_path: str | Path) -> Path:
    """Resolve a character name (``spider``) or a model folder path to its folder.

    Raises:
        ConfigError: the name is unknown; the message lists the valid names.
    """
    candidate = Path(name_or_path)
    if candidate.is_dir() and (candidate / "task.toml").is_file():
        return candidate.resolve()
    root = models_root()
    folder = root / str(name_or_path)
    if (folder / "task.toml").is_file():
        return folder
    valid = ", ".join(available_characters()) or "(none)"
    raise ConfigError(
        f"unknown character {str(name_or_path)!r}; valid characters: {valid} "
        "(or pass the path of a model folder that holds a task.toml)"
    )


def actuated_joints(name: str) -> tuple[str, ...]:
    """The joints a bundled character's actuators drive, in actuator order.

    Read from ``<name>.xml`` with the standard library's XML parser, so that the
    hardware side (which must not import MuJoCo) can check rig files against it.
    """
    import xml.etree.ElementTree as ET

    model_file = character_dir(name) / f"{name}.xml"
    try:
        root = ET.parse(model_file).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ConfigError(f"{model_file}: cannot read the model's actuators: {exc}") from exc
    joints = []
    for actuator in root.iter("actuator"):
        for element in actuator:
            joint = element.get("joint")
            if joint:
                joints.append(joint)
    return tuple(joints)
