# Chaplygin sleigh (eqs. 2.2-2.5): blade at O, centre of mass at (xi, eta), v = 0.
/**:
  ros__parameters:
    system: chaplygin_sleigh
    sleigh:
      mass: 1.0
      inertia: 0.3
      xi: 0.4
      eta: 0.0
    initial:
      omega: []
    integration:
      method: gauss4
      dt: 0.01
