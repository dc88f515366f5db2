"""Independent references for the collision tests, and the derivation of the shipped hulls.

References: the UR collision meshes read by trimesh and placed by the URDF's own kinematics
(Pinocchio's reading of the official URDF, never ur5core's frames), and the meshes' pairwise
distances through Pinocchio's URDF collision model (coal triangle BVHs, not hulls).

``ur5core/data/ur5_collision_hulls.npz`` is derived here:

For each URDF link i (rigid with DH frame i), the UR collision mesh (``meshes/ur5/collision/
*.stl``) is read with trimesh, placed in DH frame i by

    ``T_dh_i_mesh = inv(Rz(pi) @ T_base_dh_i(0)) @ T_baselink_mesh(0)``

(``T_baselink_mesh`` from Pinocchio's reading of the URDF at q = 0; ``base_link`` is our base
frame turned by pi about z), and reduced to the vertices of its convex hull (scipy / qhull).

The tests use :func:`mesh_vertices_in_dh` to check the shipped file against the meshes;
``python -m tests.ur5core.collision_reference`` rewrites it.
"""

from __future__ import annotations

import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

import ur5core
from ur5core.collision import LINK_NAMES

RZ_PI = np.diag([-1.0, -1.0, 1.0, 1.0])  # T_baselink_base
OUT = Path(ur5core.__file__).resolve().parent / "data" / "ur5_collision_hulls.npz"


def _description_dir() -> Path:
    from app.scene.model import ur_description_dir

    return ur_description_dir()


@lru_cache(maxsize=1)
def urdf_models():
    """Pinocchio's (model, collision model) of the official UR5 URDF (do not modify them)."""
    import pinocchio as pin

    desc = _description_dir()
    model, collision, _ = pin.buildModelsFromUrdf(
        str(desc / "urdf" / "ur5_robot.urdf"), [str(desc.parent.parent.parent)]
    )
    return model, collision


def mesh_vertices() -> dict[str, NDArray[np.float64]]:
    """Per link: the collision mesh's vertices (n, 3) in its own (mesh) frame, read by trimesh."""
    import trimesh

    model, collision = urdf_models()
    out = {}
    for g in collision.geometryObjects:
        link = model.frames[g.parentFrame].name
        if link in LINK_NAMES:  # not the URDF's ee_link box: no tool is modelled
            mesh = trimesh.load(g.meshPath, force="mesh")
            out[link] = np.asarray(mesh.vertices, dtype=np.float64) * np.asarray(g.meshScale)
    return out


def urdf_mesh_poses(q) -> dict[str, NDArray[np.float64]]:
    """Per link: ``T_base_mesh`` (4, 4) at ``q`` by the URDF's own kinematics (Pinocchio),
    turned into our base frame (``T_base_baselink = Rz(pi)``)."""
    import pinocchio as pin

    model, collision = urdf_models()
    data, gdata = model.createData(), pin.GeometryData(collision)
    pin.updateGeometryPlacements(model, data, collision, gdata, np.asarray(q, dtype=np.float64))
    return {
        model.frames[g.parentFrame].name: RZ_PI @ gdata.oMg[k].homogeneous
        for k, g in enumerate(collision.geometryObjects)
        if model.frames[g.parentFrame].name in LINK_NAMES
    }


def transform(T: NDArray[np.float64], V: NDArray[np.float64]) -> NDArray[np.float64]:
    return V @ T[:3, :3].T + T[:3, 3]


def lowest_moving_vertex(q) -> float:
    """The lowest z [m] of the moving links' collision-mesh vertices at ``q`` (6,), placed by
    the URDF's kinematics: the floor distance of the arm (the base stands on the floor)."""
    poses = urdf_mesh_poses(q)
    meshes = _cached_mesh_vertices()
    return min(
        float(transform(poses[k], V)[:, 2].min()) for k, V in meshes.items() if k != "base_link"
    )


@lru_cache(maxsize=1)
def _cached_mesh_vertices() -> dict[str, NDArray[np.float64]]:
    return mesh_vertices()


def mesh_vertices_in_dh() -> dict[str, NDArray[np.float64]]:
    """Per link: every collision-mesh vertex (n, 3) in DH frame i [m], placed at q = 0."""
    dh = ur5core.UR5().frames(np.zeros(6))
    poses = urdf_mesh_poses(np.zeros(6))
    return {
        link: transform(np.linalg.inv(dh[LINK_NAMES.index(link)]) @ poses[link], V)
        for link, V in mesh_vertices().items()
    }


@lru_cache(maxsize=1)
def _mesh_collision_model():
    model, collision = urdf_models()
    index = {model.frames[g.parentFrame].name: k for k, g in enumerate(collision.geometryObjects)}
    return model, collision, index


def mesh_distances(q, pairs) -> NDArray[np.float64]:
    """Distances [m] between the UR collision meshes (coal BVH: 0 or less when they touch) of
    the named link ``pairs`` at each configuration of ``q`` (n, 6), by the URDF's kinematics."""
    import coal
    import pinocchio as pin

    model, collision, index = _mesh_collision_model()
    data, gdata = model.createData(), pin.GeometryData(collision)
    out = np.empty((len(q), len(pairs)))
    request = coal.DistanceRequest()
    for n, qn in enumerate(np.asarray(q, dtype=np.float64)):
        pin.updateGeometryPlacements(model, data, collision, gdata, qn)
        for p, (a, b) in enumerate(pairs):
            ia, ib = index[a], index[b]
            result = coal.DistanceResult()
            coal.distance(
                collision.geometryObjects[ia].geometry,
                coal.Transform3s(gdata.oMg[ia].rotation, gdata.oMg[ia].translation),
                collision.geometryObjects[ib].geometry,
                coal.Transform3s(gdata.oMg[ib].rotation, gdata.oMg[ib].translation),
                request,
                result,
            )
            out[n, p] = result.min_distance
    return out


def hull_pair_distances(params, q, pair_names, floor_z: float = 0.0) -> NDArray[np.float64]:
    """Signed distances [m] of the named pairs at one configuration ``q`` (6,), straight from
    coal (not through Pinocchio's geometry model): each shipped hull rebuilt by coal's own
    qhull and placed by ``ur5core.kinematics.frames``, GJK/EPA to 1e-10; a floor pair is the
    lowest placed hull vertex above ``floor_z``."""
    import coal

    from ur5core.collision import FLOOR, link_hulls

    F = ur5core.kinematics.frames(params, np.asarray(q, dtype=np.float64))
    hulls = [np.asarray(H, dtype=np.float64) for H in link_hulls()]
    shapes = []
    for H in hulls:
        points = coal.StdVec_Vec3s()
        for p in H:
            points.append(p)
        shapes.append(coal.Convex.convexHull(points, False, None))
    request = coal.DistanceRequest()
    request.gjk_tolerance = request.epa_tolerance = 1e-10
    out = np.empty(len(pair_names))
    for n, (a, b) in enumerate(pair_names):
        i = LINK_NAMES.index(a)
        if b == FLOOR:
            out[n] = transform(F[i], hulls[i])[:, 2].min() - floor_z
            continue
        j = LINK_NAMES.index(b)
        result = coal.DistanceResult()
        coal.distance(
            shapes[i],
            coal.Transform3s(F[i][:3, :3], F[i][:3, 3]),
            shapes[j],
            coal.Transform3s(F[j][:3, :3], F[j][:3, 3]),
            request,
            result,
        )
        out[n] = result.min_distance
    return out


def hull_vertices() -> dict[str, NDArray[np.float64]]:
    from scipy.spatial import ConvexHull

    return {link: V[np.sort(ConvexHull(V).vertices)] for link, V in mesh_vertices_in_dh().items()}


def main() -> int:
    hulls = hull_vertices()
    np.savez_compressed(OUT, **{link: hulls[link] for link in LINK_NAMES})
    for link in LINK_NAMES:
        print(f"{link}: {len(hulls[link])} hull vertices")
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
