# EPS diagnosis case (docs/diagnosis-tests.md); the trace comes from iswhm_dsl.diagnosis.eps_traces.
case: eps_regulator_fault
description: "From 35 s the charge regulator stops charging: the battery discharges in sun."
spec: ../eps.yaml
trace: ../traces/regulator_fault.csv
period_ms: 1000
expect:
  culprits: ["Health_reg"]
  onset_ms: 35000
  within_ms: 3000
  healthy: [{from_ms: 0, to_ms: 34999}]
