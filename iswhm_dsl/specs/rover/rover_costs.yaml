# Execution costs of the rover task set (specs/rover/rover.oil) for `iswhm schedule`.
# Worst-case times on the NXT's 48 MHz ARM7TDMI; see docs/simulator.md ("Cost model") for how they
# are estimated. They are the costs the software load (nxt_sim/rover/software.py) charges per job in the
# nominal case (one queued message per TaskComm run), so the bounds also hold for that load.
# A `resource:` block is a critical section (GetResource ... ReleaseResource); its length feeds
# the ceiling-protocol blocking of the response-time analysis.
clock_hz: 48000000
tick_isr_us: 8            # 1 ms interrupt: SignalCounter(SysTimerCnt), alarms, motor/sonar drivers

tasks:
  TaskSensor:             # 10 ms acquisition
    stack: 192
    body:
      - compute_us: 60    # encoders, touch, battery ADC, cached sonar and accelerometer (I2C) values
      - resource: ResRoverState          # raw reading + history
        body: [{compute_us: 20}]
      - resource: ResMsgQueue            # post the reading
        body: [{compute_us: 15}]

  TaskComm:               # 10 ms message-queue handler, one message, logged to the file store
    stack: 320
    body:
      - resource: ResMsgQueue            # peek the head
        body: [{compute_us: 15}]
      - compute_us: 30
      - resource: ResFileStore           # one flash record write
        body: [{compute_us: 250}]
      - resource: ResMsgQueue            # pop it
        body: [{compute_us: 15}]
      - resource: ResRoverState          # deliver to the control input
        body: [{compute_us: 20}]
      - resource: ResMsgQueue            # queue empty: done
        body: [{compute_us: 15}]

  TaskControl:            # 20 ms control law
    stack: 224
    body:
      - resource: ResRoverState
        body: [{compute_us: 20}]
      - compute_us: 120
      - resource: ResRoverState
        body: [{compute_us: 20}]

  TaskLog:                # 200 ms status/health log
    stack: 384
    body:
      - resource: ResRoverState
        body: [{compute_us: 40}]
      - compute_us: 200
      - resource: ResFileStore
        body: [{compute_us: 1500}]

  TaskISWHM:              # 500 ms, Listing 1 of the paper
    stack: 640
    deadline_ms: 500
    body:
      - resource: ResRoverState          # read the sensor values
        body: [{compute_us: 40}]
      - compute_us: 400                  # iswhm_preprocess_data: discretise, averages, min/max
      - compute_us: 15000                # iswhm_reason: evaluate + differentiate (paper: ~15 ms), a budget
                                         # above the certified bfp32 C's measured worst case, 157,882
                                         # cycles = 3.3 ms (bench/tables_targets.py)
      - resource: ResRoverState          # iswhm_results: publish posteriors
        body: [{compute_us: 20}]
