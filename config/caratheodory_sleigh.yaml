# Caratheodory's sleigh (eqs. 3.1-3.2): no constraint, viscous friction k on v.
/**:
  ros__parameters:
    system: caratheodory_sleigh
    sleigh:
      mass: 1.0
      inertia: 0.3
      xi: 0.4
      eta: 0.0
      friction: 5.0
    initial:
      omega: []
    integration:
      method: gauss4
      dt: 0.01
