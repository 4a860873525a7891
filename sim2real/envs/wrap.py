"""``sim2real wrap-onnx``: check an ONNX policy trained on a sim2real env against that env,
and give it sim2real's metadata (the graph work is policy/onnx_wrap.py's).

The policy must read the env's observations (by default all of them, in the env's order;
``--observations`` names the ones it was trained on) and give one normalized action per
joint in the env's joint order. The wrapped file then runs in ``sim2real evaluate`` and,
when it reads only ``qpos:``/``qvel:`` entries, in ``sim2real deploy``: the deploy loop
builds only those from a servo bus.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import onnx

from sim2real.errors import ConfigError
from sim2real.policy.onnx_wrap import TOLERANCE_RAD, check_sizes, verify_wrapped, wrap_model
from sim2real.policy.policy_file import atomic_write_bytes
from sim2real.sim.character import load_character
from sim2real.sim.observations import QPOS, QVEL, NamedObservations


@dataclass(frozen=True)
class Wrapped:
    """What ``wrap_onnx`` wrote.

    Attributes:
        error_rad: max |wrapped - source mapped to targets| over the check's observations.
        not_deployable: observations the deploy loop cannot build (task features).
    """

    out: Path
    character: str
    observation_names: tuple[str, ...]
    joint_names: tuple[str, ...]
    error_rad: float
    not_deployable: tuple[str, ...]


def wrap_onnx(
    source: Path,
    character: str | Path,
    out: Path,
    observations: tuple[str, ...] | None = None,
    force: bool = False,
) -> Wrapped:
    """Wrap ``source`` for ``character`` (a bundled name or a model folder) into ``out``.

    Raises:
        ConfigError: an unreadable file, an unknown observation name, an input size that
            is not the number of observations or an output size that is not the number
            of joints (the names are listed), or ``out`` exists without ``force``.
    """
    source, out = Path(source), Path(out)
    if out.exists() and not force:
        raise ConfigError(f"-o {out}: exists; choose another file or pass --force")
    if not source.is_file():
        raise ConfigError(f"{source}: no such ONNX file")
    try:  # onnx.load also reads weights kept beside it (X.onnx.data, torch's large exports)
        model = onnx.load(str(source))
    except Exception as exc:  # protobuf's DecodeError, a missing external-data file, ...
        raise ConfigError(
            f"{source}: not an ONNX model, or its external data file is missing "
            f"({type(exc).__name__}: {exc})"
        ) from exc
    data = model.SerializeToString()  # the whole model, external weights included
    char = load_character(character)
    names = NamedObservations(char, observations).names
    joints = char.scene.joint_names
    check_sizes(model, str(source), names, joints, char.name)
    lo, hi = char.scene.joint_range[:, 0], char.scene.joint_range[:, 1]
    center, half = (lo + hi) / 2.0, 0.5 * (hi - lo)
    metadata = {
        "character": char.name,
        "joint_names": json.dumps(list(joints)),
        "observation_names": json.dumps(list(names)),
        "control_dt": repr(char.config.control_dt),
        "model_sha256": char.model_sha256,
        "policy_sha256": hashlib.sha256(data).hexdigest(),
        "wrapped_from": source.name,
    }
    wrapped = wrap_model(model, str(source), metadata, center, half)
    error = verify_wrapped(model, wrapped, str(source), names, joints, center, half)
    if not error <= TOLERANCE_RAD:
        raise ConfigError(
            f"{source}: the wrapped graph differs from the source's actions mapped to targets "
            f"by {error:.3g} rad (> {TOLERANCE_RAD}); {out} was not written"
        )
    atomic_write_bytes(out, wrapped.SerializeToString())
    features = tuple(n for n in names if not n.startswith((QPOS, QVEL)))
    return Wrapped(out, char.name, names, joints, error, features)
