# Generated from deadband_overlap.yaml by iswhm_dsl.diagnosis.scenario_cases.
case: deadband_overlap
description: "The speed controller's dead-bands overlap from t = 6000 ms on (a software update with the flaw)."
scenario: ../../scenarios/deadband_overlap.yaml
expect:
  culprits: ["Health_SW"]
  onset_ms: 6000
  within_ms: 1000
  threshold: 0.5
  tolerate: [{nodes: ["Health_SW"], until_ms: 4300, above: 0.4}]
