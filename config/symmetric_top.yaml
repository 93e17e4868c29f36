# A symmetric top, I = diag(1, 1, 2): the Euler top with a family of steady motions.
# Besides the line of the symmetry axis e3, every rotation about an equatorial axis
# is steady (the plane wz = 0).  The start is 0.03 rad/s off that plane: wz stays
# constant and the equatorial part of omega turns about e3 at (I3 - I1) / I1 * wz,
# so the motion drifts along the family (its members are degenerate: the
# linearisation decides nothing, and the monitor reports no event).
/**:
  ros__parameters:
    system: euler_top
    euler_top:
      inertia: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 2.0]
    initial:
      omega: [1.0, 0.0, 0.03]
    integration:
      method: gauss4
      dt: 0.01
