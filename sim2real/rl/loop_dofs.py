"""The degrees of freedom a model's closed loops leave its servos: a fresh network's
outputs per degree of freedom instead of one per servo (``sim2real ppo --loop-dofs``).

An equality constraint that closes a loop (the snowboarder's front binding welds the right
foot to the board) leaves the servos on it fewer degrees of freedom than there are servos:
the snowboarder's four leg servos (ankles and knees) and its passive right hip form a planar
loop of two. Targets off those two only squeeze the loop against the weld (the shipped
network's legs spend more torque squeezing than moving, models/snowboarder/README.md).

``output_basis`` is a matrix M (servos x k): a network's k outputs u give the servos'
pre-tanh outputs z = M u (the MLP's targets are ``center + half_range * tanh(z)``), so its
targets stay, to first order about the home pose, on what the loops allow; a servo on no
loop keeps an output of its own. Folded into the network's last layer, M makes an ordinary
policy file (``fold_output``).
"""

from __future__ import annotations

import mujoco
import numpy as np

from sim2real.errors import ConfigError
from sim2real.sim.character import Character

_FREE = int(mujoco.mjtJoint.mjJNT_FREE)
_TOL = 1e-9


def equality_jacobian(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The rows of the constraint Jacobian (nefc x nv, dense) that the model's active
    equality constraints hold, at ``data``'s state (after ``mj_forward``)."""
    nv = model.nv
    if mujoco.mj_isSparse(model):
        dense = np.zeros((data.nefc, nv))
        for row in range(data.nefc):
            start, count = data.efc_J_rowadr[row], data.efc_J_rownnz[row]
            columns = data.efc_J_colind[start : start + count]
            dense[row, columns] = data.efc_J[start : start + count]
    else:
        dense = data.efc_J[: data.nefc * nv].reshape(data.nefc, nv)
    return dense[data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]


def output_basis(character: Character) -> np.ndarray:
    """M (servos x k), ``character``'s servos in actuator order: a column per servo on no
    loop (its own output, a unit column), then an orthonormal basis of the motions the
    loops leave their servos at the home pose, each servo's share scaled by the loop's mean
    half range over its own, so that an output of 1 moves a loop about as far as it moves
    a single servo. Read from the home keyframe's equality constraints.

    Raises:
        ConfigError: no equality constraint closes a loop through the servos (nothing to
            reduce: the flag would change nothing).
    """
    scene = character.scene
    model = scene.model
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, scene.home_key_id)
    mujoco.mj_forward(model, data)
    jac = equality_jacobian(model, data)
    # every joint but the free root: the loops as seen from the root, held still
    dofs = [d for d in range(model.nv) if int(model.jnt_type[model.dof_jntid[d]]) != _FREE]
    on_loop = [d for d in dofs if jac.size and np.abs(jac[:, d]).max() > _TOL]
    servo_dofs = [int(model.jnt_dofadr[model.joint(name).id]) for name in scene.joint_names]
    looped = [i for i, d in enumerate(servo_dofs) if d in on_loop]
    free = [i for i, d in enumerate(servo_dofs) if d not in on_loop]
    name = character.name
    if not looped:
        raise ConfigError(
            f"--loop-dofs: no equality constraint of {name}'s model closes a loop through its "
            "servos, so each servo is a degree of freedom already; drop --loop-dofs"
        )
    # the loop's motions over all its joints (passive ones too), then their servo rows
    _, sv, vt = np.linalg.svd(jac[:, on_loop])
    rank = int(np.sum(sv > _TOL * sv[0]))
    motions = vt[rank:].T  # (joints on the loop, loop dofs)
    rows = [on_loop.index(servo_dofs[i]) for i in looped]
    u, su, _ = np.linalg.svd(motions[rows], full_matrices=False)
    basis = u[:, su > 1e-6]  # orthonormal over the looped servos [rad per unit]
    if basis.shape[1] >= len(looped):
        raise ConfigError(
            f"--loop-dofs: {name}'s loops leave its servos {len(looped)} degrees of freedom, "
            "one per servo: there is nothing to reduce; drop --loop-dofs"
        )
    looped_half = scene.joint_half_range[looped]
    out = np.zeros((len(servo_dofs), len(free) + basis.shape[1]))
    for column, i in enumerate(free):
        out[i, column] = 1.0
    out[looped, len(free) :] = basis * (looped_half.mean() / looped_half)[:, None]
    return out


def fold_output(
    layers: list[tuple[np.ndarray, np.ndarray]], basis: np.ndarray | None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """``layers`` whose last layer gives k outputs u, as layers giving the servos' M u
    (``basis`` M; None: unchanged)."""
    if basis is None:
        return layers
    *hidden, (w, b) = layers
    return [*hidden, (basis @ w, basis @ b)]


def project_output(
    layers: list[tuple[np.ndarray, np.ndarray]], basis: np.ndarray
) -> list[tuple[np.ndarray, np.ndarray]]:
    """A per-servo network's ``layers`` with the last one mapped to k outputs (the least-
    squares u for its z: a fresh network's drawn weights, as near as the basis allows)."""
    *hidden, (w, b) = layers
    inverse = np.linalg.pinv(basis)
    return [*hidden, (inverse @ w, inverse @ b)]
