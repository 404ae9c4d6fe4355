# EPS diagnosis case (docs/diagnosis-tests.md); the trace comes from iswhm_dsl.diagnosis.eps_traces.
case: eps_battery_degraded
description: "From 35 s the battery sags to about 7.15 V and heats by 4 degC/s."
spec: ../eps.yaml
trace: ../traces/battery_degraded.csv
period_ms: 1000
expect:
  culprits: ["Health_batt"]
  onset_ms: 35000
  within_ms: 8000
  healthy: [{from_ms: 0, to_ms: 34999}]
