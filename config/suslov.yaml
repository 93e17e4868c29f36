# Suslov top (eq. 1.6): rigid body about a fixed point, (a, omega) = 0.
/**:
  ros__parameters:
    system: suslov
    suslov:
      inertia: [2.0, 0.0, 1.0, 0.0, 3.0, 0.8, 1.0, 0.8, 4.0]
      constraint: [0.0, 0.0, 1.0]
    initial:
      omega: []
    integration:
      method: gauss4
      dt: 0.01
