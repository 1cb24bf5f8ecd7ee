# hapnet-master on the master host of a two-host deployment, with simulated drives
# (the operator's hand of the paper scenario).
# For real drives, write a file with 'base: master.yaml' and the 'drive:' and 'control:' sections
# of ../config/hardware-master.yaml. Installed as /etc/hapnet/master.yaml. Paths are relative to
# this file; units are SI.
side: master                # which side of the bilateral pair this node is
rate_hz: 1000                 # control loop rate [Hz]; the same on both hosts
duration_s: 0                 # 0: run until SIGINT/SIGTERM (systemctl stop)
stop_at_scenario_end: false   # keep running after the simulated scenario has been played
status_interval_s: 1.0        # status line period on stderr/journal [s] (0: none)
stats_file: ""                # statistics JSON written at exit ("": none; the unit sets one)

drive:
  backend: sim                # sim: simulated plant in the process; can: CiA 402 drives
  scenario: ../scenarios/paper.yaml   # plant, hand and intent; also the angles and gains

control: {}                   # overrides of the scenario's gains (Table 1 of the paper)

watchdog:
  peer_timeout_s: 0.05        # no slave sample arrived for longer than this: safe state [s]
  max_delay_s: 0.3            # slave samples older than this (incl. their time on the way,
                              # from the round trip) never couple, or make a coupled
                              # side safe; keep it above one-way delay + peer_timeout_s [s]
  ramp_in_s: 1.0              # soft coupling when the slave appears or comes back [s]
  safe_ramp_s: 0.02           # from the last command to the safe command [s]
  safe_action: hold           # hold: keep position locally; disable: ramp to zero, then off
  recouple_after_samples: 20  # consecutive fresh samples before coupling again
  hold_kp_per_s2: 1.0e4       # local position hold in the safe state [1/s^2]
  hold_kv_per_s: 200.0        # [1/s]

link_emulator:                # off (all zero) on a real network
  delay_s: 0.0                # extra one-way delay on received samples [s]
  jitter_s: 0.0               # uniform extra delay on top, up to this [s]
  loss_rate: 0.0              # fraction of received samples dropped
  seed: 1                     # random seed of jitter and loss

realtime:
  lock_memory: true           # mlockall (systemd: LimitMEMLOCK=infinity)
  priority: 80                # SCHED_FIFO priority of the loop (systemd: LimitRTPRIO=90)
  cpu: -1                     # pin the loop to this CPU (an isolated one, e.g. 1); -1: any
  cpu_dma_latency_us: 0       # PM QoS while the loop runs: idle CPUs stay awake (-1 = leave)

dds:
  domain: 0                   # the same on master, slave and analyzer
  topic_prefix: hapnet_       # one prefix per master/slave pair sharing a network
  publish_from: thread        # a real link can go down: a blocking send must not stall the loop
  config_file: cyclonedds-master-host.xml   # interface and peer addresses of this host
  security:
    enabled: true             # DDS Security: authenticated, access-controlled, encrypted
    directory: security       # credentials from ../security/make-credentials.sh --out <this>
    identity: master          # uses <identity>.pem, <identity>.key, <identity>-permissions.p7s
