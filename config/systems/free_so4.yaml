# The free rigid body in four dimensions (Manakov's top): so(4) with the basis
# E_ij = e_i e_j^T - e_j e_i^T (i < j), M = J Omega + Omega J with
# J = diag(1, 2, 3.5, 5), so the inertia on E_ij is J_i + J_j.  No constraint.
# Its steady motions are the Omega with [J, Omega^2] = 0: five linear families
# (the two so(3) ideals of so(4), and the planes span(E12, E34), span(E13, E24),
# span(E14, E23)) and no isolated line (docs/paper.md, "Families of steady motions").
name: free_so4
labels: [w12, w13, w14, w23, w24, w34]
basis:
  - [[0, 1, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 0]]
  - [[0, 0, 1, 0], [0, 0, 0, 0], [-1, 0, 0, 0], [0, 0, 0, 0]]
  - [[0, 0, 0, 1], [0, 0, 0, 0], [0, 0, 0, 0], [-1, 0, 0, 0]]
  - [[0, 0, 0, 0], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 0]]
  - [[0, 0, 0, 0], [0, 0, 0, 1], [0, 0, 0, 0], [0, -1, 0, 0]]
  - [[0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 0, 1], [0, 0, -1, 0]]
inertia:
  - [3.0, 0, 0, 0, 0, 0]
  - [0, 4.5, 0, 0, 0, 0]
  - [0, 0, 6.0, 0, 0, 0]
  - [0, 0, 0, 5.5, 0, 0]
  - [0, 0, 0, 0, 7.0, 0]
  - [0, 0, 0, 0, 0, 8.5]
