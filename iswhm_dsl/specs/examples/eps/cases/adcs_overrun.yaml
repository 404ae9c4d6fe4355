# EPS diagnosis case (docs/diagnosis-tests.md); the trace comes from iswhm_dsl.diagnosis.eps_traces.
case: eps_adcs_overrun
description: "From 35 s the ADCS task misses most of its deadlines."
spec: ../eps.yaml
trace: ../traces/adcs_overrun.csv
period_ms: 1000
expect:
  culprits: ["adcs.health"]
  onset_ms: 35000
  within_ms: 3000
  healthy: [{from_ms: 0, to_ms: 34999}]
