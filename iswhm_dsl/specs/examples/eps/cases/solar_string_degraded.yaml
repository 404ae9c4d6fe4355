# EPS diagnosis case (docs/diagnosis-tests.md); the trace comes from iswhm_dsl.diagnosis.eps_traces.
case: eps_solar_string_degraded
description: "From 35 s string 1 delivers 0.8 A instead of 1.8 A in sun."
spec: ../eps.yaml
trace: ../traces/solar_string_degraded.csv
period_ms: 1000
expect:
  culprits: ["strings[1].health"]
  onset_ms: 35000
  within_ms: 3000
  healthy: [{from_ms: 0, to_ms: 34999}]
