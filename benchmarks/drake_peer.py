"""Drake's MultibodyPlant from the same URDF, as an optional benchmark peer.

``pydrake`` is not a dependency of tripend-pin: :func:`load` returns None when
it cannot be imported, and the benchmark table then says "absent".  The plant
is continuous (``time_step=0``) and parsed from ``robot.urdf`` by pydrake's
``Parser``, so it sees the same links, inertias and joint damping as Pinocchio;
its coordinates are the URDF joint angles (relative coordinates, like raw
Pinocchio), mapped by joint name.  Operations:

* mass matrix: ``CalcMassMatrix``;
* forward dynamics: the cart force on the applied-generalised-force input port,
  then ``EvalTimeDerivatives`` (joint damping included by Drake);
* linearisation (force input): the AutoDiffXd plant (``ToAutoDiffXd``) with the
  state and force seeded by ``InitializeAutoDiff``, gradients by ``ExtractGradient``;
* linearisation (cart-acceleration input): the force linearisation at the force
  that realises the acceleration, with the constraint ``a_0 = u`` eliminated
  (``d a_links = A_links - B_links / B_cart A_cart``);
* internal dynamics: ``CalcMassMatrix``, ``CalcBiasTerm``,
  ``CalcGravityGeneralizedForces`` and the joint damping, solved for the links.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["DrakePeer", "load"]


class DrakePeer:
    """The benchmark operations on a Drake MultibodyPlant (see module docstring).

    Parameters
    ----------
    robot : tripend_pin.CartPendulum
        Supplies the URDF text and the joint names (in Pinocchio's order).
    """

    def __init__(self, robot: Any) -> None:
        from pydrake.autodiffutils import ExtractGradient, InitializeAutoDiff
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant

        self._init_ad, self._grad = InitializeAutoDiff, ExtractGradient
        plant = MultibodyPlant(time_step=0.0)
        parser = Parser(plant)
        if hasattr(parser, "AddModelsFromString"):
            parser.AddModelsFromString(robot.urdf, "urdf")
        else:  # pydrake before 1.14
            parser.AddModelFromString(robot.urdf, "urdf")
        plant.Finalize()
        self.plant = plant
        self.ctx = plant.CreateDefaultContext()
        names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
        joints = [plant.GetJointByName(name) for name in names]
        nq = robot.nq
        if plant.num_positions() != nq or plant.num_velocities() != nq:
            raise RuntimeError(f"Drake plant has {plant.num_positions()} positions, expected {nq}")
        # Drake coordinate i  <->  Pinocchio joint order
        self._pq = np.array([j.position_start() for j in joints])
        self._pv = np.array([j.velocity_start() for j in joints])
        damping = np.array([float(j.default_damping()) if hasattr(j, "default_damping") else float(j.damping())
                            for j in joints])
        self._damping = np.empty(nq)
        self._damping[self._pv] = damping
        self.nq, self.nx = nq, 2 * nq
        self._port = plant.get_applied_generalized_force_input_port()
        self._tau = np.zeros(nq)
        self._fix_actuation(plant, self.ctx, np.zeros(plant.num_actuated_dofs()))
        self._port.FixValue(self.ctx, self._tau)
        self.ad_plant = plant.ToAutoDiffXd()
        self.ad_ctx = self.ad_plant.CreateDefaultContext()
        self._ad_port = self.ad_plant.get_applied_generalized_force_input_port()
        self._fix_actuation(self.ad_plant, self.ad_ctx,
                            np.asarray(self._init_ad(np.zeros(plant.num_actuated_dofs()))).reshape(-1))

    @staticmethod
    def _fix_actuation(plant: Any, ctx: Any, value: np.ndarray) -> None:
        if plant.num_actuated_dofs() > 0:
            plant.get_actuation_input_port().FixValue(ctx, value)

    # ------------------------------------------------------------------ coordinates
    def from_pinocchio(self, qr: np.ndarray, vr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio (URDF joint order) positions/velocities -> Drake's vectors."""
        q = np.empty(self.nq)
        v = np.empty(self.nq)
        q[self._pq] = qr
        v[self._pv] = vr
        return q, v

    def to_pinocchio_matrix(self, M: np.ndarray) -> np.ndarray:
        """A Drake (nq, nq) matrix in Pinocchio's joint order."""
        return M[np.ix_(self._pv, self._pv)]

    def to_pinocchio_vector(self, a: np.ndarray) -> np.ndarray:
        """A Drake (nq,) velocity-space vector in Pinocchio's joint order."""
        return a[self._pv]

    # ------------------------------------------------------------------ operations (Drake coordinates)
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)``, shape (nq, nq)."""
        self.plant.SetPositions(self.ctx, q)
        return self.plant.CalcMassMatrix(self.ctx)

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: float) -> np.ndarray:
        """Accelerations for the cart force ``tau``, shape (nq,)."""
        self.plant.SetPositions(self.ctx, q)
        self.plant.SetVelocities(self.ctx, v)
        self._tau[self._pv[0]] = tau
        self._port.FixValue(self.ctx, self._tau)
        return self.plant.EvalTimeDerivatives(self.ctx).CopyToVector()[self.nq:]

    def linearize_force(self, q: np.ndarray, v: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """``(A (nx, nx), B (nx, 1))`` of ``[q; v]' `` for the cart force, by AutoDiffXd."""
        nx = self.nx
        z = np.asarray(self._init_ad(np.concatenate([q, v, [tau]]))).reshape(-1)
        self.ad_plant.SetPositionsAndVelocities(self.ad_ctx, z[:nx])
        force = np.array([z[nx] * 0.0] * self.nq)
        force[self._pv[0]] = z[nx]
        self._ad_port.FixValue(self.ad_ctx, force)
        G = self._grad(self.ad_plant.EvalTimeDerivatives(self.ad_ctx).CopyToVector())
        return G[:, :nx], G[:, nx:]

    def _h(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.plant.SetPositions(self.ctx, q)
        self.plant.SetVelocities(self.ctx, v)
        M = self.plant.CalcMassMatrix(self.ctx)
        h = self.plant.CalcBiasTerm(self.ctx) - self.plant.CalcGravityGeneralizedForces(self.ctx) + self._damping * v
        return M, h

    def internal_dynamics(self, q: np.ndarray, v: np.ndarray, u: float) -> np.ndarray:
        """Accelerations of all coordinates but the cart for the cart acceleration ``u``, shape (nq - 1,)."""
        M, h = self._h(q, v)
        c = self._pv[0]
        rest = np.delete(np.arange(self.nq), c)
        return np.linalg.solve(M[np.ix_(rest, rest)], -(h[rest] + M[rest, c] * u))

    def linearize(self, q: np.ndarray, v: np.ndarray, u: float) -> tuple[np.ndarray, np.ndarray]:
        """``(A (nx, nx), B (nx, 1))`` for the cart-acceleration input (the cart row is ``B = e_cart``)."""
        M, h = self._h(q, v)
        c, nq = self._pv[0], self.nq
        e = np.zeros(nq)
        e[c] = 1.0
        minv = np.linalg.solve(M, e)
        a_free = np.linalg.solve(M, -h)
        tau = (u - a_free[c]) / minv[c]
        A, B = self.linearize_force(q, v, tau)
        row = nq + c
        k = B[nq:, 0] / B[row, 0]
        Au = A.copy()
        Au[nq:] = A[nq:] - np.outer(k, A[row])
        Bu = np.zeros_like(B)
        Bu[nq:, 0] = k
        return Au, Bu


def load(robot: Any) -> tuple[DrakePeer | None, str]:
    """``(DrakePeer, "pydrake <version>")`` when pydrake is importable, else ``(None, reason)``."""
    try:
        import pydrake
    except ImportError as exc:
        return None, f"absent (pydrake not importable: {exc})"
    try:
        return DrakePeer(robot), f"pydrake {getattr(pydrake, '__version__', '(version unknown)')}"
    except Exception as exc:  # a Drake version with another API: report it, do not fail the benchmark
        return None, f"failed to load ({type(exc).__name__}: {exc})"
