# Generated from spurious_touch.yaml by iswhm_dsl.diagnosis.scenario_cases.
case: spurious_touch
description: "A 40 ms spurious touch pulse at t = 6000 ms, obstacle far; the control task stops on it."
scenario: ../../scenarios/spurious_touch.yaml
expect:
  culprits: ["Health_SW"]
  onset_ms: 6000
  within_ms: 1000
  threshold: 0.5
  tolerate: [{nodes: ["Health_SW"], until_ms: 4300, above: 0.4}]
