# hapnet-master on one machine (loopback), simulated drives: the operator's hand of
# deploy/scenarios/paper.yaml. Paths are relative to this file. Units are SI.
side: master
rate_hz: 10000                # loop rate [Hz]: the paper's 10 kHz (Table 1: 0.1 ms)
duration_s: 0                 # 0: run until SIGINT/SIGTERM ...
stop_at_scenario_end: true    # ... or until the hand's scenario has been played once
status_interval_s: 1.0        # status line period (0: none)
stats_file: ""                # statistics JSON written at exit ("" = none)

drive:
  backend: sim                # the in-process plant (CiA 402: *-can.yaml, hardware-*.yaml)
  scenario: ../scenarios/paper.yaml   # plant, hand and intent; also gives angles and gains

control: {}                   # overrides of the scenario's gains; delay_compensation: none | tdpa; peer_signals: integral | received

watchdog:
  peer_timeout_s: 0.05        # no slave sample arrived for longer than this: safe state
  max_delay_s: 0.3            # slave samples older than this (incl. their time on the way,
                              # from the round trip) never couple, or make a coupled
                              # side safe; keep it above one-way delay + peer_timeout_s
  ramp_in_s: 1.0              # soft coupling after the peer appears
  safe_ramp_s: 0.02           # from the last command to the safe command
  safe_action: hold           # hold: keep position locally; disable: ramp to zero, then off
  recouple_after_samples: 20  # consecutive fresh samples before re-coupling

realtime:
  lock_memory: true           # mlockall; a warning without CAP_IPC_LOCK
  priority: 80                # SCHED_FIFO; a warning without CAP_SYS_NICE (0 = normal)
  cpu: -1                     # pin the loop thread (-1 = any)
  cpu_dma_latency_us: 0       # PM QoS while the loop runs: idle CPUs stay awake (-1 = leave)

dds:
  domain: 0
  topic_prefix: hapnet_       # topics: <prefix>master_state, <prefix>slave_state, <prefix>modes
  config_file: ../dds/cyclonedds-loopback.xml
