# Generated from accelerometer_fault.yaml by iswhm_dsl.diagnosis.scenario_cases.
case: accelerometer_fault
description: "Accelerometer axis 1 (lateral) becomes erratic from t = 6000 ms on."
scenario: ../../scenarios/accelerometer_fault.yaml
expect:
  culprits: ["acc[1].health"]
  onset_ms: 6000
  within_ms: 1000
  threshold: 0.5
  tolerate: [{nodes: ["Health_SW"], until_ms: 4300, above: 0.4}]
