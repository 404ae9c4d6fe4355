# Generated from right_tread_sand.yaml by iswhm_dsl.diagnosis.scenario_cases.
case: right_tread_sand
description: "The right tread loses its grip in sand from t = 6000 ms on."
scenario: ../../scenarios/right_tread_sand.yaml
expect:
  culprits: ["R_motor.tread_health"]
  onset_ms: 6000
  within_ms: 1000
  threshold: 0.5
  tolerate: [{nodes: ["Health_SW"], until_ms: 4300, above: 0.4}]
