# EPS diagnosis case (docs/diagnosis-tests.md); the trace comes from iswhm_dsl.diagnosis.eps_traces.
case: eps_nominal
description: "90 s of orbit: payload on 15.1-25.3 s, eclipse 55.3-75.5 s; no fault: every health node stays above 0.5."
spec: ../eps.yaml
trace: ../traces/nominal.csv
period_ms: 1000
expect:
  culprits: none
