# Health model of a small satellite's electrical power subsystem (EPS): two solar-array strings,
# a charge regulator, a 2S Li-ion battery, the regulated 5 V bus with its loads, and two
# flight-software tasks watched by a task monitor. Every SENSOR and CMD variable says which integer
# signal it observes (sampled every 200 ms; the ISWHM runs every 1000 ms): traces of these signals
# replay with `iswhm replay`, and cases/*.yaml run with `iswhm test` (docs/diagnosis-tests.md).
iswhm: 1
model: eps
description: "Electrical power subsystem of a small satellite: solar strings, charge regulator, battery, bus, software tasks."

import:
  lib: modules/eps_lib.yaml

variables:
  # ---- commands and context ---------------------------------------------------------------------
  Cmd_sun:
    kind: CMD
    description: "Sunlit (the whole period) or in eclipse, from the orbit propagator (sun_flag: 1 = sunlit)."
    states: [eclipse, sun]
    evidence: {signal: sun_flag, window: {min: 5}, thresholds: [1]}   # sunlit for the whole period
    prior: [0.35, 0.65]
  Cmd_payload:
    kind: CMD
    description: "The payload is commanded on (payload_on: 1 = on): about 1.8 A more load."
    states: [off, on]
    evidence: {signal: payload_on, window: {max: 5}, thresholds: [1]}   # on at some time in the period
    prior: [0.7, 0.3]

  # ---- health nodes (besides the modules' strings[i].health and the tasks' health) -------------
  Health_batt:
    kind: HEALTH
    description: "Battery: degraded = lost capacity or a weak cell (voltage sags, the pack heats)."
    states: [ok, degraded]
    prior: [0.98, 0.02]
  Health_reg:
    kind: HEALTH
    description: "Charge regulator: fault = it stops passing array current to the battery."
    states: [ok, fault]
    prior: [0.98, 0.02]
  Health_bus:
    kind: HEALTH
    description: "Power bus and its loads: short = a latch-up or a shorted harness draws excess current."
    states: [ok, short]
    prior: [0.985, 0.015]

  # ---- status: what the power system is doing ---------------------------------------------------
  Array_power:
    kind: STATUS
    description: "Power the array delivers: full with both strings nominal, none with neither delivering."
    states: [full, partial, none]
    parents: ["strings[0].output", "strings[1].output"]
    function:
      "nominal, nominal": full
      "none, none": none
      default: partial
  Load:
    kind: STATUS
    description: "Bus load: nominal (1.5 A housekeeping), high (payload on), excessive (a short)."
    states: [nominal, high, excessive]
    parents: [Cmd_payload, Health_bus]
    cpt:
      "off, ok":  [0.97, 0.025, 0.005]
      "on, ok":   [0.1, 0.88, 0.02]
      "*, short": [0.02, 0.08, 0.9]
  Charging:
    kind: STATUS
    description: "Battery current: charging when the array covers the load through a working regulator."
    states: [charging, idle, discharging]
    parents: [Array_power, Health_reg, Load]
    cpt:
      "full, ok, *":            [0.95, 0.045, 0.005]
      "partial, ok, *":         [0.6, 0.3, 0.1]
      "full, ok, excessive":    [0.1, 0.2, 0.7]
      "partial, ok, excessive": [0.05, 0.15, 0.8]
      "none, ok, *":            [0.005, 0.045, 0.95]
      "*, fault, *":            [0.02, 0.18, 0.8]
  Batt_voltage:
    kind: STATUS
    description: "Battery terminal voltage class: a degraded pack or an excessive load pulls it down."
    states: [normal, low, critical]
    parents: [Health_batt, Load]
    cpt:
      "ok, nominal":       [0.991, 0.006, 0.003]
      "ok, high":          [0.95, 0.045, 0.005]
      "ok, excessive":     [0.4, 0.45, 0.15]
      "degraded, nominal": [0.2, 0.6, 0.2]
      "degraded, *":       [0.1, 0.5, 0.4]
  Batt_temp:
    kind: STATUS
    description: "Battery temperature: a degraded pack heats."
    states: [normal, hot]
    parents: [Health_batt]
    cpt: {ok: [0.98, 0.02], degraded: [0.4, 0.6]}
  Bus_voltage:
    kind: STATUS
    description: "The regulated 5 V bus: it browns out only when the battery is critical."
    states: [regulated, low]
    parents: [Batt_voltage]
    cpt: {normal: [0.995, 0.005], low: [0.97, 0.03], critical: [0.3, 0.7]}

  # ---- sensors (signals in mA, mV, 0.1 degC) ------------------------------------------------------
  Sensor_charge:
    kind: SENSOR
    description: "Battery current in mA (positive = charging), mean over the period."
    evidence: {signal: charge_ma, window: {avg: 5}, thresholds: [-100, 100], hysteresis: 20,
               states: [discharging, idle, charging]}
    sensor: {reads: Charging, noise: 0.002}
  Sensor_load:
    kind: SENSOR
    description: "Bus load current in mA, mean over the period."
    evidence: {signal: load_ma, window: {avg: 5}, thresholds: [2500, 4500], hysteresis: 50}
    sensor: {reads: Load, noise: 0.002}
  Sensor_vbat:
    kind: SENSOR
    description: "Battery voltage in mV, mean over the period: critical below 6.8 V, low below 7.4 V."
    evidence: {signal: batt_mv, window: {avg: 5}, thresholds: [6800, 7400], hysteresis: 20,
               states: [critical, low, normal]}
    sensor: {reads: Batt_voltage, noise: 0.002}
  Sensor_vbus:
    kind: SENSOR
    description: "Bus voltage in mV, lowest sample of the period: low below 4.75 V."
    evidence: {signal: bus_mv, window: {min: 5}, thresholds: [4750], states: [low, regulated]}
    sensor: {reads: Bus_voltage, noise: 0.002}
  Sensor_temp:
    kind: SENSOR
    description: "Battery temperature in 0.1 degC, highest sample of the period: hot from 45 degC."
    evidence: {signal: batt_temp_dc, window: {max: 5}, thresholds: [450]}
    sensor: {reads: Batt_temp, noise: 0.002}

instances:
  strings:
    module: lib.solar_string
    description: "the two strings of the solar array"
    count: 2
    ports: {sun: Cmd_sun}

  adcs:
    module: lib.sw_task
    description: "attitude determination and control task"
    args: {tag: adcs}
    ports: {bus: Bus_voltage}
  comms:
    module: lib.sw_task
    description: "communications task"
    args: {tag: comms}
    ports: {bus: Bus_voltage}

rules:
  charging_needs_the_array:
    description: "the battery reads as charging only while the array delivers"
    if: "Sensor_charge == charging"
    then: "Array_power != none"
    weight: 0.98
