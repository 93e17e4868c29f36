# n-dimensional Suslov problem (Section 1): SO(n), Omega_ij = 0 for 2 <= i < j <= n.
/**:
  ros__parameters:
    system: suslov_son
    suslov_son:
      n: 4
      mass_tensor: []
    initial:
      omega: []
    integration:
      method: gauss4
      dt: 0.01
