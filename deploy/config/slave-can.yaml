# hapnet-slave on CAN, on this machine: CiA 402 drives in place of the in-process plant. Here
# the drives are hapnet-drives (deploy/config/drives-slave.yaml) reached over cannelloni (CAN
# over UDP); for a real bus use socketcan:can0 (deploy/config/hardware-slave.yaml). Like a real
# device's config it names no scenario: the angles, the gains and the limits are given here.
# Paths are relative to this file. Units are SI.
side: slave
rate_hz: 1000                 # CAN FD at 5 Mbit/s carries five drives' PDOs at 1 kHz (bus-load check)
duration_s: 0                 # 0: run until SIGINT/SIGTERM
stop_at_scenario_end: false   # drives have no scenario to finish
status_interval_s: 1.0        # status line period (0: none)
stats_file: ""                # statistics JSON written at exit ("" = none)

drive:
  backend: can
  can:
    bus_load_limit: 0.8        # refuse to start above 80% worst-case bus load
    boot_timeout_s: 3.0        # boot-up message after NMT reset communication [s]
    sdo_timeout_s: 0.2         # per SDO transfer during configuration [s]
    heartbeat_producer_ms: 10  # written to 0x1017 of every drive [ms]
    heartbeat_timeout_s: 0.05  # no heartbeat for this long: safe state [s]
    max_missed_tpdo: 25        # consecutive cycles without a TPDO: safe state (3 on a real
                               # bus; here the drives are a process on a shared VM, whose
                               # vCPUs are sometimes stolen for 10+ ms)
    enable_timeout_s: 1.0      # time allowed to reach Operation Enabled [s]
    max_rx_frames_per_cycle: 0 # frames taken per bus and cycle at most (0: 8 per drive + 64)
    max_send_failures: 3       # cycles in a row with a failed send (TX queue full): fault
    buses:
      - transport: cannelloni:127.0.0.1:20111:20110   # remote host:port, local port
        bitrate_bps: 1000000     # the bus the gateway (or hapnet-drives) stands for
        fd: true                 # 5 axes at 1 kHz do not fit classic CAN (1205 us per cycle)
        data_bitrate_bps: 5000000
        nodes: [1, 2, 3, 4, 5]   # CANopen node id of axis 1, 2, ...
    axes:
      counts_per_m: 1.0e8        # 10 nm per count
      rated_force_N: 5.0         # force of 1000 per mille (0x6076): 5 mN steps, +-164 N range
      sign: 1                    # +1, or -1 where a drive counts the other way
      write_position_limit: true # limits.travel_* as the drives' 0x607D (they enforce it too)
      write_max_torque: true     # control.current_limit_A x Kt as the drives' 0x6072

angles_deg: [-100, 25, 70, 110, 150]   # actuator angles [deg]: thumb, then the four fingers

control:                      # Table 1, with the friction identified on the (virtual) device
  nominal_mass_kg: 0.5        # M_n [kg]
  nominal_force_constant_N_per_A: 33.0   # Kt_n [N/A]
  kp_per_s2: 1.0e4            # [1/s^2]
  kv_per_s: 200.0             # [1/s]
  kf_m_per_s2_N: 1.0          # [(m/s^2)/N]
  dob_cutoff_rad_s: 600.0     # [rad/s]
  rfob_cutoff_rad_s: 600.0    # [rad/s]
  velocity_cutoff_rad_s: 20000.0   # [rad/s]
  current_limit_A: 10.0       # |I_ref| limit [A]
  rfob_friction: {coulomb_N: 0.18, viscous_N_s_per_m: 0.9}

limits:                       # each one trips the safe state within one cycle (latched)
  travel_min_m: -0.05         # travel window per axis [m] (a number for all, or a list)
  travel_max_m: 0.05
  velocity_max_m_per_s: 1.0   # |velocity| limit [m/s]

watchdog:
  peer_timeout_s: 0.05        # no master sample arrived for longer than this: safe state [s]
  max_delay_s: 0.3            # master samples older than this (incl. their time on the way,
                              # from the round trip) never couple, or make a coupled
                              # side safe; keep it above one-way delay + peer_timeout_s [s]
  ramp_in_s: 1.0              # soft coupling after the peer appears [s]
  safe_ramp_s: 0.02           # from the last command to the safe command [s]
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
