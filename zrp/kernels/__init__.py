"""Compiled kernels for kinematic trees, and the one traversal they share.

* :mod:`~zrp.kernels.tree_model`: a :class:`zrp.Robot` as the kernels read it (two flat
  arrays, made once per robot) and the per-call workspace;
* :mod:`~zrp.kernels.passes`: the outward pass over the parent array (joint rotations and
  levers, link velocities and accelerations) and the inward passes (forces, composite and
  articulated inertias), written once;
* :mod:`~zrp.kernels.tree_dynamics`: inverse dynamics, the mass matrix, bias forces and
  forward dynamics (the paper's H and C + g with a factorisation that keeps the tree's
  sparsity; the articulated-body recursion), built from those passes;
* :mod:`~zrp.kernels.tree_kinematics`: frame poses, frame Jacobians, the centre of mass and
  the centroidal momentum matrix.

Every vector of link j is a "star" vector (the paper's eq 17 on): expressed in link j's own
zero-position axes, which at the zero position are the base axes, so the only data are the
zero-position vectors of :class:`zrp.Robot` and the only rotation per revolute joint is
R(q_j, u_0j) (eq 1b), relative to its parent link. Link j's reference point O_j is the centre
of joint j as a point of link j.
"""
