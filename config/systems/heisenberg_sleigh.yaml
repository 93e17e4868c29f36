# A custom EPS system given by structure constants: the Heisenberg algebra
# [e1, e2] = e3 with a skew inertia and one constraint, p = 2.
name: heisenberg_sleigh
labels: [a, b, c]
structure_constants:
  - [[0, 0, 0], [0, 0, 1], [0, 0, 0]]
  - [[0, 0, -1], [0, 0, 0], [0, 0, 0]]
  - [[0, 0, 0], [0, 0, 0], [0, 0, 0]]
inertia:
  - [2.0, 0.3, 0.5]
  - [0.3, 1.0, 0.2]
  - [0.5, 0.2, 1.5]
constraints:
  - [0.0, 1.0, 1.0]
