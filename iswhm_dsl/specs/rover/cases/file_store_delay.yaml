# Generated from file_store_delay.yaml by iswhm_dsl.diagnosis.scenario_cases.
case: file_store_delay
description: "File-store writes fail from t = 6000 ms on; the message queue backs up and control data arrive late."
scenario: ../../scenarios/file_store_delay.yaml
expect:
  culprits: ["Health_FS"]
  onset_ms: 6000
  within_ms: 1000
  threshold: 0.5
  tolerate: [{nodes: ["Health_SW"], until_ms: 4300, above: 0.4}]
