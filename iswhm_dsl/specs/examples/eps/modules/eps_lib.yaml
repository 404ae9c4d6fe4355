# Reusable pieces of the EPS health model (../eps.yaml): a solar-array string and a monitored
# flight-software task. This file holds only modules; eps.yaml imports it.
iswhm: 1

modules:
  solar_string:
    description: "one string of the solar array: its health, its output and the current sensor on it"
    params: {prior: [0.98, 0.02]}       # ok, degraded
    ports: [sun]                       # Cmd_sun: is the spacecraft sunlit?
    variables:
      health:
        kind: HEALTH
        description: "Solar string ${index}: degraded = cells lost or a cracked interconnect (low current in sun)."
        states: [ok, degraded]
        prior: ${prior}
      output:
        kind: STATUS
        description: "What string ${index} delivers: full current in sun, little when degraded, none in eclipse."
        states: [nominal, low, none]
        parents: [sun, health]
        cpt:
          "eclipse, *":    [0.001, 0.009, 0.99]
          "sun, ok":       [0.99, 0.005, 0.005]
          "sun, degraded": [0.05, 0.75, 0.2]
      current:
        kind: SENSOR
        description: "Current of string ${index} in mA, averaged over the ISWHM period."
        evidence:
          signal: sa_ma.${index}
          window: {avg: 5}
          thresholds: [200, 1500]
          hysteresis: 20
          states: [none, low, nominal]
        sensor: {reads: output, noise: 0.002}

  sw_task:
    description: "a periodic flight-software task watched by the task monitor's deadline-miss counter"
    params: {tag: null, prior: [0.97, 0.03]}   # ok, overrun
    ports: [bus]                              # Bus_voltage: a browned-out bus also makes tasks miss
    variables:
      health:
        kind: HEALTH
        description: "The ${tag} task: overrun = it exceeds its budget (a loop that does not terminate, a blocked resource)."
        states: [ok, overrun]
        prior: ${prior}
      misses:
        kind: SENSOR
        description: "Samples of the ISWHM period in which the task monitor saw a ${tag} deadline miss: 2 or more of 5 is missing."
        states: [ok, missing]
        parents: [health, bus]
        evidence:
          signal: sw.misses.${tag}
          window: {count: 5}
          thresholds: [2]
        cpt:
          "ok, regulated": [0.995, 0.005]
          "ok, low":       [0.5, 0.5]
          "overrun, *":    [0.2, 0.8]
