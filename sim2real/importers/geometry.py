"""The maths of the X3D import: X3D transforms, Y-up to Z-up, primitives from meshes.

All lengths in metres, angles in radians. Matrices are 4x4 homogeneous affine
transforms acting on column vectors; rotations are 3x3 orthonormal matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: X3D (x, y, z) -> MuJoCo (-x, z, y): the inverse of the axis conversion that Blender's X3D
#: exporter applies by default (Forward: Z, Up: Y), so the MuJoCo world is the Blender world
#: (Z up). It is a rotation (determinant +1) and its own inverse.
X3D_TO_MUJOCO = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])

_ORTHO_TOL = 1e-4  # relative tolerance for "these axes are perpendicular / equally scaled"


def axis_angle_matrix(axis: np.ndarray, angle: float) -> np.ndarray:
    """3x3 rotation about ``axis`` by ``angle`` [rad] (X3D SFRotation); zero axis -> identity."""
    norm = float(np.linalg.norm(axis))
    if norm < 1e-12 or angle == 0.0:
        return np.eye(3)
    x, y, z = np.asarray(axis, dtype=float) / norm
    c, s = np.cos(angle), np.sin(angle)
    t = 1.0 - c
    return np.array(
        [
            [t * x * x + c, t * x * y - s * z, t * x * z + s * y],
            [t * x * y + s * z, t * y * y + c, t * y * z - s * x],
            [t * x * z - s * y, t * y * z + s * x, t * z * z + c],
        ]
    )


def affine(linear: np.ndarray | None = None, translation: np.ndarray | None = None) -> np.ndarray:
    """A 4x4 transform from a 3x3 linear part and a translation [m]."""
    matrix = np.eye(4)
    if linear is not None:
        matrix[:3, :3] = linear
    if translation is not None:
        matrix[:3, 3] = translation
    return matrix


def x3d_transform(
    translation: np.ndarray,
    rotation: np.ndarray,
    scale: np.ndarray,
    center: np.ndarray,
    scale_orientation: np.ndarray,
) -> np.ndarray:
    """The 4x4 matrix of an X3D Transform node: T * C * R * SR * S * -SR * -C.

    ``rotation`` and ``scale_orientation`` are X3D axis-angle quadruples (x y z angle).
    """
    rot = axis_angle_matrix(rotation[:3], float(rotation[3]))
    scale_rot = axis_angle_matrix(scale_orientation[:3], float(scale_orientation[3]))
    linear = rot @ scale_rot @ np.diag(scale) @ scale_rot.T
    return affine(translation=translation + center) @ affine(linear) @ affine(translation=-center)


def to_mujoco(matrix: np.ndarray) -> np.ndarray:
    """An X3D world transform expressed in the MuJoCo (Z-up) world."""
    return affine(X3D_TO_MUJOCO) @ matrix


def rigid_frame(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position [m] and rotation of a transform with its scale (and any mirror) removed."""
    linear = matrix[:3, :3]
    u, _, vt = np.linalg.svd(linear)
    rot = u @ vt
    if np.linalg.det(rot) < 0:  # a mirrored object: keep a right-handed frame
        rot = rot @ np.diag([-1.0, 1.0, 1.0])
    return matrix[:3, 3].copy(), rot


def axis_directions(matrix: np.ndarray) -> np.ndarray:
    """Unit world directions (3x3, one per column) of a transform's local x, y and z axes."""
    linear = matrix[:3, :3]
    norms = np.linalg.norm(linear, axis=0)
    if np.any(norms < 1e-12):
        raise ValueError("a local axis has zero scale")
    return linear / norms


@dataclass(frozen=True)
class Primitive:
    """A box, cylinder or sphere in its shape's own (local) frame.

    Attributes:
        kind: "box", "cylinder" or "sphere".
        center: local centre [m].
        half: box half extents along local x, y, z; cylinder (radius, half length, 0);
            sphere (radius, 0, 0) [m].
        axis: the cylinder's local axis (0, 1 or 2); X3D's Cylinder is along y (1).
    """

    kind: str
    center: np.ndarray
    half: np.ndarray
    axis: int = 1


@dataclass(frozen=True)
class PlacedGeom:
    """A primitive in the world: MuJoCo type, size [m], position [m], rotation, volume [m^3]."""

    kind: str
    size: np.ndarray
    pos: np.ndarray
    rot: np.ndarray
    volume: float


def fit_primitive(points: np.ndarray) -> Primitive | None:
    """The box, cylinder or sphere whose surface carries every mesh vertex, or None.

    Blender's exporter writes its primitives (Cube, Cylinder, UV sphere, Ico sphere) as
    meshes; their vertices, in the object's own frame, identify them: a box has every
    vertex on a corner of the bounding box; a cylinder has two caps of equal radius about
    one axis; a sphere has every vertex at one distance from the centre.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(points) < 4:
        return None
    low, high = points.min(axis=0), points.max(axis=0)
    center, half = (low + high) / 2.0, (high - low) / 2.0
    scale = float(half.max())
    if scale <= 0 or np.any(half < 1e-9 * scale):
        return None
    tol = 1e-3 * scale
    offset = points - center
    if np.all(np.abs(np.abs(offset) - half) < tol):
        return Primitive("box", center, half)
    for axis in range(3):
        radial = [i for i in range(3) if i != axis]
        r1, r2 = half[radial]
        on_caps = np.all(np.abs(np.abs(offset[:, axis]) - half[axis]) < tol)
        if on_caps and abs(r1 - r2) < tol:
            distance = np.linalg.norm(offset[:, radial], axis=1)
            rim = distance > tol  # centre vertices of "triangle fan" caps lie on the axis
            if np.all(np.abs(distance[rim] - r1) < 0.02 * r1):
                return Primitive("cylinder", center, np.array([r1, half[axis], 0.0]), axis)
    distance = np.linalg.norm(offset, axis=1)
    radius = float(distance.max())
    if np.all(np.abs(distance - radius) < 0.01 * radius):
        return Primitive("sphere", center, np.array([radius, 0.0, 0.0]))
    return None


def place(primitive: Primitive, world: np.ndarray) -> PlacedGeom:
    """The primitive under the world transform ``world`` (MuJoCo frame), as a MuJoCo geom.

    Raises:
        ValueError: the transform shears the shape, or scales a cylinder unevenly across
            its axis (the message says which).
    """
    linear = world[:3, :3]
    columns = linear.T  # the images of the local x, y, z unit vectors
    norms = np.linalg.norm(columns, axis=1)
    if np.any(norms < 1e-12):
        raise ValueError("it is scaled to zero along an axis")
    gram = (columns @ columns.T) / np.outer(norms, norms)
    if np.max(np.abs(gram - np.eye(3))) > _ORTHO_TOL:
        raise ValueError(
            "its transform shears it (a non-uniformly scaled parent with a rotated child)"
        )
    dirs = columns / norms[:, None]
    pos = world[:3, :3] @ primitive.center + world[:3, 3]
    if primitive.kind == "box":
        size = primitive.half * norms
        rot = _right_handed(dirs.T)
        return PlacedGeom("box", size, pos, rot, float(8.0 * np.prod(size)))
    if primitive.kind == "cylinder":
        axis = primitive.axis
        radial = [i for i in range(3) if i != axis]
        if abs(norms[radial[0]] - norms[radial[1]]) > _ORTHO_TOL * norms[radial].max():
            raise ValueError("it is scaled unevenly across its axis (an elliptic cylinder)")
        radius = primitive.half[0] * norms[radial[0]]
        half_length = primitive.half[1] * norms[axis]
        z = dirs[axis]
        x = dirs[radial[0]]
        rot = np.column_stack([x, np.cross(z, x), z])
        volume = float(np.pi * radius**2 * 2.0 * half_length)
        return PlacedGeom("cylinder", np.array([radius, half_length, 0.0]), pos, rot, volume)
    radii = primitive.half[0] * norms
    rot = _right_handed(dirs.T)
    volume = float(4.0 / 3.0 * np.pi * np.prod(radii))
    if np.ptp(radii) <= _ORTHO_TOL * radii.max():
        return PlacedGeom("sphere", np.array([radii[0], 0.0, 0.0]), pos, rot, volume)
    return PlacedGeom("ellipsoid", radii, pos, rot, volume)


def _right_handed(rot: np.ndarray) -> np.ndarray:
    """Flip the x column of a mirrored frame (boxes and ellipsoids are symmetric)."""
    if np.linalg.det(rot) < 0:
        rot = rot @ np.diag([-1.0, 1.0, 1.0])
    return rot


def lowest_point(kind: str, size: np.ndarray, pos: np.ndarray, rot: np.ndarray) -> float:
    """World z [m] of the lowest point of a placed box, cylinder, sphere or ellipsoid."""
    if kind == "box":
        return float(pos[2] - np.sum(np.abs(rot[2, :]) * size))
    if kind == "cylinder":
        axis_z = abs(rot[2, 2])
        return float(pos[2] - axis_z * size[1] - size[0] * np.sqrt(max(0.0, 1.0 - axis_z**2)))
    if kind == "sphere":
        return float(pos[2] - size[0])
    return float(pos[2] - np.sqrt(np.sum((rot[2, :] * size) ** 2)))  # ellipsoid
