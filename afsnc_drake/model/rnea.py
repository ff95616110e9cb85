"""Inverse dynamics of many samples at once: the recursive Newton-Euler algorithm,
vectorized over the samples with numpy, on the kinematic tree and the inertias of a
MultibodyPlant.

The true f(x) of eq. (15) needs, at every logged sample, ``D(q) a + C(q, v) w + g(q)``,
which true_dynamics.model_terms gets from two inverse dynamics. With Drake's calls, one per
sample each, that was about a third of a paper run's cost; here one pass of numpy
operations on (3, N) arrays serves all N samples (docs/PERFORMANCE.md). The compiled
``model_terms`` of afsnc_drake/csrc/step.c runs the same algorithm one sample at a time on
the tree :func:`pack_tree` packs (about four times faster; used where the compiled control
step is). Drake stays the reference: the tests hold both to Drake's mass matrix, bias term
and gravity at random states (1e-12).

Supported: trees of revolute joints whose child frame is the joint frame (every URDF
revolute joint) and weld joints, rooted at the world; :func:`tree_model` returns None for
anything else (a prismatic or floating joint), and the caller falls back to Drake.
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import BodyIndex, JointIndex
from pydrake.systems.framework import Context

_TOL = 1e-12


@dataclasses.dataclass(frozen=True)
class _Joint:
    """One joint of the tree: the child body's inboard joint."""

    parent: int  # index into the tree's bodies (-1: the world)
    child: int
    R_PF: np.ndarray  # (3, 3) rotation of the joint's frame F in the parent body's frame
    p_PF: np.ndarray  # (3,) origin of F in the parent body's frame
    axis: np.ndarray  # (3,) unit axis in F (= in M and in the child); zero for a weld
    dof: int  # the joint's velocity index (-1: a weld)
    R_FM: np.ndarray  # (3, 3) a weld's fixed rotation (identity for a revolute joint)
    p_FM: np.ndarray  # (3,) a weld's fixed offset


@dataclasses.dataclass(frozen=True)
class TreeModel:
    """A plant's kinematic tree and inertias, for :func:`inverse_dynamics`.

    Attributes:
        joints: the joints in topological order (a parent before its children).
        mass: (B,) body masses.
        com: (B, 3) centres of mass in the body frames.
        inertia_com: (B, 3, 3) rotational inertias about the centres of mass, in the
            body frames.
        gravity: (3,) the gravity vector in the world.
        num_velocities: nv.
    """

    joints: tuple
    mass: np.ndarray
    com: np.ndarray
    inertia_com: np.ndarray
    gravity: np.ndarray
    num_velocities: int


def tree_model(plant: MultibodyPlant, context: Context) -> typing.Optional["TreeModel"]:
    """The tree of a finalized ``plant`` with the inertias of ``context`` (its mass
    overrides), or None when the plant has joints :func:`inverse_dynamics` does not
    support.

    Args:
        plant: a finalized MultibodyPlant.
        context: its context.
    """
    world = plant.world_body().index()
    # (Any: the joints' own methods, revolute_axis and X_FM, are their subclasses')
    by_child: dict[BodyIndex, typing.Any] = {}
    for i in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(i))
        kind = joint.type_name()
        X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame()
        if kind not in ("revolute", "weld") or (
            kind == "revolute" and not np.allclose(X_CM.GetAsMatrix4(), np.eye(4), atol=_TOL)
        ):
            return None
        by_child[joint.child_body().index()] = joint
    # Every moving body must hang from the world through these joints.
    order, depth_of = [], {world: 0}
    pending = dict(by_child)
    while pending:
        ready = [b for b, j in pending.items() if j.parent_body().index() in depth_of]
        if not ready:
            return None  # a body whose parent is not connected to the world
        for b in sorted(ready, key=int):
            depth_of[b] = depth_of[pending[b].parent_body().index()] + 1
            order.append(pending.pop(b))
    bodies = [j.child_body().index() for j in order]
    slot = {b: k for k, b in enumerate(bodies)}
    joints, masses, coms, inertias = [], [], [], []
    for joint in order:
        X_PF = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        if joint.type_name() == "revolute":
            axis, dof = np.asarray(joint.revolute_axis(), float), joint.velocity_start()
            R_FM, p_FM = np.eye(3), np.zeros(3)
        else:
            X_FM = joint.X_FM()
            X_FM = X_FM.GetAsMatrix4() if hasattr(X_FM, "GetAsMatrix4") else X_FM
            X_CM = joint.frame_on_child().GetFixedPoseInBodyFrame().GetAsMatrix4()
            X = X_FM @ np.linalg.inv(X_CM)  # the child's frame in F
            axis, dof, R_FM, p_FM = np.zeros(3), -1, X[:3, :3], X[:3, 3]
        parent = joint.parent_body().index()
        joints.append(
            _Joint(
                parent=-1 if parent == world else slot[parent],
                child=slot[joint.child_body().index()],
                R_PF=np.asarray(X_PF.rotation().matrix()),
                p_PF=np.asarray(X_PF.translation()),
                axis=axis,
                dof=dof,
                R_FM=R_FM,
                p_FM=p_FM,
            )
        )
        M = plant.get_body(joint.child_body().index()).CalcSpatialInertiaInBodyFrame(context)
        m, c = M.get_mass(), np.asarray(M.get_com())
        I_o = M.CalcRotationalInertia().CopyToFullMatrix3()
        masses.append(m)
        coms.append(c)
        inertias.append(I_o - m * (np.dot(c, c) * np.eye(3) - np.outer(c, c)))
    return TreeModel(
        joints=tuple(joints),
        mass=np.array(masses),
        com=np.array(coms).reshape(-1, 3),
        inertia_com=np.array(inertias).reshape(-1, 3, 3),
        gravity=np.asarray(plant.gravity_field().gravity_vector(), float),
        num_velocities=plant.num_velocities(),
    )


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for (3, N) arrays (or a (3, 1) column and a (3, N) array)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        np.multiply(a[j], b[k], out=out[i])
        out[i] -= a[k] * b[j]
    return out


class _Rotation:
    """The rotation R_PC = R_PF Rot(k, q) of a revolute joint at N angles (or a fixed
    one), applied to (3, N) vectors without forming N matrices."""

    def __init__(
        self,
        R_PF: np.ndarray,
        axis: typing.Optional[np.ndarray] = None,
        angle: typing.Any = None,  # (N,) angles, with an axis
    ) -> None:
        self.R_PF = R_PF
        self.k = None if axis is None else axis[:, None]
        if axis is not None:
            self.K = np.array(
                [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
            )
            self.c = np.cos(angle)
            s = np.sin(angle)
            self.sin = {1.0: s, -1.0: -s}
            self.versine = 1.0 - self.c

    def _rot(self, x: np.ndarray, sign: float) -> np.ndarray:
        # Rodrigues: x cos + (k x x) sin + k (k . x)(1 - cos), with sin of the sign's angle.
        if self.k is None:
            return x
        out = x * self.c
        out += (self.K @ x) * self.sin[sign]
        out += self.k * ((self.k.T @ x) * self.versine)
        return out

    def apply(self, x: np.ndarray) -> np.ndarray:
        """R_PC x: a child-frame vector in the parent's frame."""
        return self.R_PF @ self._rot(x, 1.0)

    def apply_t(self, x: np.ndarray) -> np.ndarray:
        """R_PC^T x: a parent-frame vector in the child's frame."""
        return self._rot(self.R_PF.T @ x, -1.0)


def inverse_dynamics(
    model: TreeModel, q: npt.ArrayLike, v: npt.ArrayLike, vdot: npt.ArrayLike
) -> np.ndarray:
    """``D(q) vdot + C(q, v) v + g(q)`` (the textbook signs: gravity on the left) at N
    samples, by the recursive Newton-Euler algorithm on the tree.

    Args:
        model: a :class:`TreeModel`.
        q, v, vdot: (N, nv) positions, velocities and accelerations.

    Returns:
        The (N, nv) generalized forces.
    """
    q, v, vdot = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (q, v, vdot))
    N = q.shape[0]
    B = len(model.joints)
    zeros = np.zeros((3, N))
    # (Any: each list is filled per body as the pass reaches it)
    rot: list[typing.Any] = [None] * B  # per body: rotation parent -> child
    r_P: list[typing.Any] = [None] * B  # its offset
    w: list[typing.Any] = [None] * B  # in the body's frame, (3, N)
    wd: list[typing.Any] = [None] * B
    a: list[typing.Any] = [None] * B
    for j in model.joints:
        if j.dof >= 0:
            R = _Rotation(j.R_PF, j.axis, q[:, j.dof])
            r = j.p_PF[:, None]
        else:
            R = _Rotation(j.R_PF @ j.R_FM)
            r = (j.p_PF + j.R_PF @ j.p_FM)[:, None]
        if j.parent < 0:  # the world: at rest (no terms of w, wd), accelerating up
            a_o = np.broadcast_to(-model.gravity[:, None], (3, N))  # against gravity
            w_c = wd_c = None
        else:
            w_p, wd_p, a_p = w[j.parent], wd[j.parent], a[j.parent]
            # The child's origin is on the joint axis (the parent's frame point r).
            r_N = np.broadcast_to(r, (3, N))
            a_o = a_p + _cross(wd_p, r_N) + _cross(w_p, _cross(w_p, r_N))
            w_c, wd_c = R.apply_t(w_p), R.apply_t(wd_p)
        if j.dof >= 0:
            k = j.axis[:, None]
            spin = k * v[:, j.dof]
            if w_c is None:
                w_c, wd_c = spin, k * vdot[:, j.dof]
            else:
                wd_c = wd_c + k * vdot[:, j.dof] + _cross(w_c, spin)
                w_c = w_c + spin
        elif w_c is None:  # welded to the world
            w_c = wd_c = zeros
        rot[j.child], r_P[j.child] = R, np.broadcast_to(r, (3, N))
        w[j.child], wd[j.child], a[j.child] = w_c, wd_c, R.apply_t(a_o)
    force: list[typing.Any] = [None] * B
    moment: list[typing.Any] = [None] * B  # on each body from its parent, at its origin
    for k in range(B):
        c = np.broadcast_to(model.com[k][:, None], (3, N))
        m, inertia = model.mass[k], model.inertia_com[k]
        a_c = a[k] + _cross(wd[k], c) + _cross(w[k], _cross(w[k], c))
        F = m * a_c
        n_c = inertia @ wd[k] + _cross(w[k], inertia @ w[k])
        force[k], moment[k] = F, n_c + _cross(c, F)
    tau = np.zeros((N, model.num_velocities))
    for j in reversed(model.joints):
        k = j.child
        if j.dof >= 0:
            tau[:, j.dof] = j.axis @ moment[k]
        if j.parent >= 0:  # carry this body's loads to its parent, in the parent's frame
            f_p = rot[k].apply(force[k])
            force[j.parent] = force[j.parent] + f_p
            moment[j.parent] = moment[j.parent] + rot[k].apply(moment[k]) + _cross(r_P[k], f_p)
    return tau


def pack_tree(model: TreeModel) -> np.ndarray:
    """The tree as one float64 vector, the layout the compiled ``model_terms`` of
    afsnc_drake/csrc/step.c reads: ``[B, nv, gravity (3)]``, then per joint in
    topological order (joint k's child is body k): parent (-1: the world), velocity index
    (-1: a weld), the child's rotation in the parent at q = 0 (9, row-major), the joint's
    origin in the parent (3), the axis (3), and the child's mass, centre of mass (3) and
    rotational inertia about it (9).

    Args:
        model: a :class:`TreeModel`.
    """
    rows = [[len(model.joints), model.num_velocities, *model.gravity]]
    for k, j in enumerate(model.joints):
        if j.child != k:  # tree_model numbers the bodies in the joints' order
            raise ValueError(f"joint {k} of the tree has child {j.child}")
        if j.dof >= 0:
            R, p = j.R_PF, j.p_PF
        else:
            R, p = j.R_PF @ j.R_FM, j.p_PF + j.R_PF @ j.p_FM
        rows.append(
            [
                j.parent,
                j.dof,
                *np.ravel(R),
                *p,
                *j.axis,
                model.mass[k],
                *model.com[k],
                *np.ravel(model.inertia_com[k]),
            ]
        )
    return np.concatenate([np.asarray(r, dtype=float) for r in rows])
