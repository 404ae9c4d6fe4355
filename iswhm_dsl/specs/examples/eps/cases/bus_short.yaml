# EPS diagnosis case (docs/diagnosis-tests.md); the trace comes from iswhm_dsl.diagnosis.eps_traces.
case: eps_bus_short
description: "From 35 s a short on the bus draws 3.5 A more."
spec: ../eps.yaml
trace: ../traces/bus_short.csv
period_ms: 1000
expect:
  culprits: ["Health_bus"]
  onset_ms: 35000
  within_ms: 3000
  healthy: [{from_ms: 0, to_ms: 34999}]
