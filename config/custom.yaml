# A user-defined system from a YAML file (format: docs/custom.md).
/**:
  ros__parameters:
    system: custom
    custom:
      file: config/systems/heisenberg_sleigh.yaml
    initial:
      omega: []
    integration:
      method: gauss4
      dt: 0.01
