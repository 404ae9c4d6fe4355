# Generated from nominal.yaml by iswhm_dsl.diagnosis.scenario_cases.
case: nominal
description: "Idle, drive forward toward a distant obstacle, stop on the mission end; no fault."
scenario: ../../scenarios/nominal.yaml
expect:
  culprits: none
  threshold: 0.5
  tolerate: [{nodes: ["Health_SW"], until_ms: 4300, above: 0.4}]
