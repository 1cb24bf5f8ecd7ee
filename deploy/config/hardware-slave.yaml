# hapnet-slave on a real device: five linear motors on CiA 402 drives on one CAN FD bus.
# Copy this file, adjust every value to your hardware, and run
#   hapnet-slave -c hardware-slave.yaml
# Units are SI. Paths are relative to this file.
side: slave
rate_hz: 1000                 # loop rate [Hz]; the bus-load check below must allow it
duration_s: 0                 # 0: run until SIGINT/SIGTERM (systemd stop)
stop_at_scenario_end: false   # a real operator has no scenario to finish
status_interval_s: 1.0        # status line period [s]
stats_file: /var/log/hapnet/slave-stats.json   # written at exit

drive:
  backend: can                # CiA 402 drives in cyclic synchronous torque mode (CST, mode 10)
  can:
    bus_load_limit: 0.8       # refuse to start above 80% worst-case bus load
    boot_timeout_s: 3.0       # wait this long for each drive's boot-up after NMT reset [s]
    sdo_timeout_s: 0.2        # per SDO transfer during configuration [s]
    heartbeat_producer_ms: 10 # written to 0x1017 of every drive [ms]
    heartbeat_timeout_s: 0.05 # a drive silent for this long: safe state [s]
    max_missed_tpdo: 3        # this many cycles in a row without a TPDO: safe state
    enable_timeout_s: 1.0     # every drive must reach Operation Enabled within this time [s]
    max_rx_frames_per_cycle: 0   # frames taken per bus and cycle at most (0: 8 per drive + 64);
                                 # a babbling bus then costs frames, not the loop's deadline
    max_send_failures: 3      # cycles in a row with a failed send (TX queue full): safe state
    buses:
      - transport: socketcan:can0     # bring it up with deploy/can-up.sh can0 1000000 5000000
        bitrate_bps: 1000000          # nominal (arbitration) bitrate [bit/s]
        fd: true                      # CAN FD frames (5 axes at 1 kHz need FD on one bus)
        data_bitrate_bps: 5000000     # FD data-phase bitrate [bit/s]
        nodes: [1, 2, 3, 4, 5]        # CANopen node id of axis 1 (thumb), 2, 3, 4, 5
    axes:
      counts_per_m: 1.0e8     # encoder counts per metre of travel (here 10 nm per count)
      rated_force_N: 5.0      # force at 1000 per mille of 0x6071/0x6077 (the drive's 0x6076)
      sign: [1, 1, 1, 1, 1]   # -1 where the drive's positive direction is outward
      write_position_limit: true   # write limits.travel_* as each drive's software position
                                   # limit (0x607D:01/02) so it stops there if this host dies
      write_max_torque: true       # write control.current_limit_A x Kt as max torque (0x6072)

angles_deg: [-100, 25, 70, 110, 150]   # actuator angles [deg], axis 1 (thumb) to 5: measure
                                       # them on the device; the analyzer needs the same list

control:                      # Table 1 by default; identify M_n and Kt_n on your device
  nominal_mass_kg: 0.5        # moving mass of one axis [kg]
  nominal_force_constant_N_per_A: 33.0   # force constant [N/A]
  kp_per_s2: 1.0e4            # position gain, differential mode [1/s^2]
  kv_per_s: 200.0             # velocity gain, differential mode [1/s]
  kf_m_per_s2_N: 1.0          # force gain, common mode [(m/s^2)/N]
  dob_cutoff_rad_s: 600.0     # disturbance observer cut-off [rad/s]
  rfob_cutoff_rad_s: 600.0    # reaction force observer cut-off [rad/s]
  velocity_cutoff_rad_s: 3000.0   # pseudo-differentiation cut-off [rad/s] (< pi * rate)
  current_limit_A: 3.0        # |I_ref| limit [A]: keep it at the drive's continuous rating
  rfob_friction:              # friction identified on the device, removed by the RFOB
    coulomb_N: 0.2            # [N]
    viscous_N_s_per_m: 1.0    # [N s/m]

limits:                       # every one trips the safe state within one cycle, latched until
                              # restart; measure the stroke on the device before the first run
  travel_min_m: -0.015        # travel window [m] from the encoder zero, per axis or one for all;
  travel_max_m: 0.015         # keep a few mm inside the mechanical end stops
  velocity_max_m_per_s: 0.5   # |velocity| limit [m/s]

watchdog:
  peer_timeout_s: 0.05        # no master sample arrived for longer than this: safe state [s]
  max_delay_s: 0.3            # master samples older than this (incl. their time on the way,
                              # from the round trip) never couple, or make a coupled
                              # side safe; keep it above one-way delay + peer_timeout_s [s]
  ramp_in_s: 1.0              # soft coupling when the master appears [s]
  safe_ramp_s: 0.02           # from the last command to the safe command [s]
  safe_action: hold           # hold: keep position locally; disable: ramp to zero, then off
  recouple_after_samples: 20  # fresh samples before coupling again
  hold_kp_per_s2: 1.0e4       # local position hold in the safe state [1/s^2]
  hold_kv_per_s: 200.0        # [1/s]

realtime:
  lock_memory: true           # mlockall (systemd: LimitMEMLOCK=infinity)
  priority: 80                # SCHED_FIFO priority of the loop (systemd: LimitRTPRIO=90)
  cpu: 1                      # pin the loop to an isolated CPU (isolcpus=1), -1 for any
  cpu_dma_latency_us: 0       # PM QoS while the loop runs: idle CPUs stay awake (-1 = leave)

dds:
  domain: 0                   # the same on master, slave and analyzer
  topic_prefix: hapnet_       # one prefix per master/slave pair sharing a network
  config_file: ../dds/cyclonedds-loopback.xml   # use your two-host XML (interface, peers)
