"""Generic leg inverse kinematics: damped least squares on the foot sites through MJX kinematics.

For a robot without hand-written leg IK (a described robot, :mod:`gaitjax.robots.description`),
the foot-path gaits still call ``leg_ik(feet)`` with ``feet`` (n_legs, 2): each foot's (x, z) in
its leg plane, x forward, z up (m). Here the leg plane of a leg is the base frame's x-z plane
through the leg's origin ``o``, the anchor of the leg's root joint (the actuated joint of the leg
nearest the base body) expressed in the base frame; the out-of-plane coordinate stays at its
standing value ``y_0`` (the foot's base-frame y minus ``o_y`` in the standing pose). The target of
foot ``i`` in the base frame is

    p*_i = o_i + (x_i, y_0,i, z_i).                                                     (L1)

Forward kinematics ``p_i(q_i)`` is ``mjx.kinematics`` with the base at its standing pose and the
leg joints ``q_i`` (dof,) substituted, read in the base frame: ``R^T (site_xpos - x_base)``. Its
Jacobian comes from the same pass, column by column from the world-frame joint axis ``a_j`` and
anchor ``c_j``:

    hinge:  J_j = R^T (a_j x (p_w - c_j)),   slide:  J_j = R^T a_j.                     (L2)

Each iteration takes the damped least-squares (Levenberg-Marquardt) step with error
``e = p* - p(q)`` and damping ``lambda`` (m), then clips to the joint ranges:

    dq = (J^T J + lambda^2 I)^(-1) J^T e,    q <- clip(q + dq, q_lo, q_hi).             (L3)

A fixed number of iterations (``lax.fori_loop``) starts from the standing joints every call, so
the solver is pure, jittable and vmappable. Its derivative (the gait takes target velocities as
its forward-mode derivative) is that of the converged solution, (L4) below, not a tangent
carried through every iteration. All legs are solved together (one kinematics pass serves every
leg: a foot moves only with its own leg's joints), which needs the same number of joints in
every leg. A target out of reach ends where the iterations leave it, heading for the nearest
reachable point (the least-squares solution): a finite pose inside the joint ranges, never NaN.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

#: damped least-squares iterations per call. From the standing pose, quad3 feet anywhere within
#: +-8 cm forward and +-7 cm vertically converge to 4 mm after 2, 0.1 mm after 3, 5e-6 m after 4
#: (Newton's quadratic rate, float32); a planar 0.12 + 0.14 m leg, feet within 6 cm of standing
#: and 90 % of full reach, to 6e-4 rad after 3 and 2e-5 rad after 4.
ITERATIONS = 4
#: damping lambda of (L3) (m): well below a leg's Jacobian singular values (~0.1 m/rad), so it
#: slows the step only near a stretched (singular) leg, where it keeps the step bounded.
DAMPING = 0.01


def dls_step(J, e, damping):
    """The damped least-squares step (L3) of one leg: J (3, dof), e (3,) -> dq (dof,)."""
    dof = J.shape[-1]
    A = J.T @ J + (damping**2) * jnp.eye(dof, dtype=J.dtype)
    return jnp.linalg.solve(A, J.T @ e)


class LegIK:
    """Damped least-squares leg IK of one MuJoCo model (see the module docstring).

    Args:
      mj_model: the ``mujoco.MjModel``.
      base_body: name of the body whose frame the feet are expressed in.
      leg_joints: joint names per leg, (n_legs, dof), root to tip or any order.
      foot_sites: site name per leg.
      stand_qpos: (nq,) the standing pose: base pose, warm start and out-of-plane coordinates.
      actuator_joints: the joint each actuator drives (actuator order); the output order.
      iterations, damping: of (L3).

    Calling it with ``feet`` (n_legs, 2) returns joint targets (nu,) in actuator order.
    Everything here is static; the MJX model is made on the first call.
    """

    def __init__(self, mj_model, base_body: str, leg_joints, foot_sites, stand_qpos,
                 actuator_joints, iterations: int = ITERATIONS, damping: float = DAMPING):
        import mujoco

        m = mj_model
        self.mj_model = m
        self.iterations, self.damping = int(iterations), float(damping)
        self.base_id = int(m.body(base_body).id)
        self.jnt_ids = np.array([[m.joint(j).id for j in leg] for leg in leg_joints], dtype=np.int32)
        self.qadr = m.jnt_qposadr[self.jnt_ids]  # (n_legs, dof)
        self.hinge = m.jnt_type[self.jnt_ids] == mujoco.mjtJoint.mjJNT_HINGE
        limited = m.jnt_limited[self.jnt_ids].astype(bool)
        rng = m.jnt_range[self.jnt_ids]  # (n_legs, dof, 2)
        self.q_lo = np.where(limited, rng[..., 0], -np.inf)
        self.q_hi = np.where(limited, rng[..., 1], np.inf)
        self.site_ids = np.array([m.site(s).id for s in foot_sites], dtype=np.int32)
        self.stand_qpos = np.asarray(stand_qpos, dtype=np.float64)
        self.q_stand = self.stand_qpos[self.qadr]  # (n_legs, dof)
        flat = {j: i for i, j in enumerate(np.asarray(leg_joints).reshape(-1))}
        #: for each actuator, its joint's index in the flattened (n_legs * dof) leg joints
        self.act_index = np.array([flat[j] for j in actuator_joints], dtype=np.int32)
        # the leg origin o: the anchor of the leg's root joint (the one with the shortest body
        # chain to the base), and the standing foot, both in the base frame (numpy, float64)
        d = mujoco.MjData(m)
        d.qpos[:] = self.stand_qpos
        mujoco.mj_kinematics(m, d)
        R, xb = d.xmat[self.base_id].reshape(3, 3), d.xpos[self.base_id]
        depth = lambda j: _depth(m, m.jnt_bodyid[j])  # noqa: E731
        roots = [min(leg, key=depth) for leg in self.jnt_ids]
        self.origins = (d.xanchor[roots] - xb) @ R  # (n_legs, 3)
        self.feet_stand = (d.site_xpos[self.site_ids] - xb) @ R  # (n_legs, 3)
        self.y_stand = self.feet_stand[:, 1] - self.origins[:, 1]

    @functools.cached_property
    def _mjx(self):
        from mujoco import mjx

        dev = jax.local_devices()[0]
        with jax.ensure_compile_time_eval():  # concrete arrays even when first used under jit
            mx = mjx.put_model(self.mj_model, device=dev)
            return mx, mjx.make_data(mx, device=dev)

    @property
    def n_legs(self) -> int:
        return int(self.jnt_ids.shape[0])

    @property
    def dof(self) -> int:
        return int(self.jnt_ids.shape[1])

    def feet_in_plane(self, feet_xyz):
        """Base-frame foot positions (n_legs, 3) -> leg-plane (x, z) (n_legs, 2), inverse of (L1)."""
        rel = jnp.asarray(feet_xyz) - self.origins
        return jnp.stack([rel[:, 0], rel[:, 2]], axis=-1)

    def targets(self, feet):
        """(L1): leg-plane feet (n_legs, 2) -> base-frame targets (n_legs, 3)."""
        feet = jnp.asarray(feet)
        o = jnp.asarray(self.origins, feet.dtype)
        y = jnp.asarray(self.y_stand, feet.dtype)
        return o + jnp.stack([feet[:, 0], y, feet[:, 1]], axis=-1)

    def fk_jac(self, q):
        """Feet (n_legs, 3) in the base frame and their Jacobians (n_legs, 3, dof), (L2)."""
        from mujoco import mjx

        mx, d0 = self._mjx
        dtype = d0.qpos.dtype
        qpos = jnp.asarray(self.stand_qpos, dtype).at[self.qadr].set(q.astype(dtype))
        d = mjx.kinematics(mx, d0.replace(qpos=qpos))
        R, xb = d.xmat[self.base_id], d.xpos[self.base_id]
        p_w = d.site_xpos[self.site_ids]  # (n_legs, 3)
        axis, anchor = d.xaxis[self.jnt_ids], d.xanchor[self.jnt_ids]  # (n_legs, dof, 3)
        col = jnp.where(self.hinge[..., None], jnp.cross(axis, p_w[:, None, :] - anchor), axis)
        J = jnp.einsum("ji,ldj->lid", R, col)  # R^T per column: (n_legs, 3, dof)
        return (p_w - xb) @ R, J

    def fk(self, q):
        """Feet (n_legs, 3) in the base frame for leg joints q (n_legs, dof)."""
        return self.fk_jac(q)[0]

    def iterate(self, feet):
        """(L1)-(L3) from the standing joints: the last iterate q (n_legs, dof) and the
        Jacobian (n_legs, 3, dof) of the iterate before it (that of the last step)."""
        _, d0 = self._mjx
        dtype = d0.qpos.dtype
        target = self.targets(jnp.asarray(feet, dtype))
        lo, hi = jnp.asarray(self.q_lo, dtype), jnp.asarray(self.q_hi, dtype)

        def body(_, carry):
            q, _ = carry
            p, J = self.fk_jac(q)
            dq = jax.vmap(dls_step, in_axes=(0, 0, None))(J, target - p, self.damping)
            return jnp.clip(q + dq, lo, hi), J  # (L3)

        q0 = jnp.asarray(self.q_stand, dtype)
        J0 = jnp.zeros(q0.shape[:1] + (3,) + q0.shape[1:], dtype)
        return jax.lax.fori_loop(0, self.iterations, body, (q0, J0))

    def solve(self, feet):
        """Leg joints (n_legs, dof) that put the feet at ``feet`` (n_legs, 2), (L1)-(L3);
        differentiable as the converged solution, (L4)."""
        return _solve(self, jnp.asarray(feet))

    def __call__(self, feet):
        """Joint targets (nu,) in actuator order for leg-plane feet (n_legs, 2)."""
        return self.solve(feet).reshape(-1)[self.act_index].astype(jnp.asarray(feet).dtype)


@functools.partial(jax.custom_jvp, nondiff_argnums=(0,))
def _solve(ik: LegIK, feet):
    return ik.iterate(feet)[0]


@_solve.defjvp
def _solve_jvp(ik: LegIK, primals, tangents):
    """Tangent of the converged IK (implicit function theorem), not of the iterations:

        dq = (J^T J + lambda^2 I)^(-1) J^T dp*,   dp* = (dx, 0, dz),                       (L4)

    with the Jacobian of the last step, and zero for a joint held at a range limit. It costs
    one small solve per leg instead of a tangent through every kinematics pass."""
    (feet,), (dfeet,) = primals, tangents
    q, J = ik.iterate(feet)
    dfeet = dfeet.astype(J.dtype)
    dp = jnp.stack([dfeet[:, 0], jnp.zeros_like(dfeet[:, 0]), dfeet[:, 1]], axis=-1)
    dq = jax.vmap(dls_step, in_axes=(0, 0, None))(J, dp, ik.damping)
    free = (q > jnp.asarray(ik.q_lo, q.dtype)) & (q < jnp.asarray(ik.q_hi, q.dtype))
    return q, jnp.where(free, dq, 0.0)


def _depth(m, body: int) -> int:
    """Number of bodies between ``body`` and the world."""
    n = 0
    while body != 0:
        body = int(m.body_parentid[body])
        n += 1
    return n


__all__ = ["DAMPING", "ITERATIONS", "LegIK", "dls_step"]
