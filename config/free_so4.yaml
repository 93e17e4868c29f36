# The free so(4) body (config/systems/free_so4.yaml): no isolated steady line, five
# families.  The default start is 1 % off the rotation in the plane e13, an unstable
# member of the family span(E13, E24) (J2 lies between J1 and J3): it leaves with
# e-folding time 4.97 s at T = 1 and comes back near -E13, again and again.
/**:
  ros__parameters:
    system: custom
    custom:
      file: config/systems/free_so4.yaml
    initial:
      omega: []
    integration:
      method: gauss4
      dt: 0.01
