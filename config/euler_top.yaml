# Euler top: no constraint, p = 3, three SLSMs (the principal axes).
/**:
  ros__parameters:
    system: euler_top
    euler_top:
      inertia: [1.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 3.0]
    initial:
      omega: []
    integration:
      method: gauss4
      dt: 0.01
