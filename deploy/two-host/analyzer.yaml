# hapnet-analyzer live on the analyzer host of a two-host deployment (or on either node host:
# then use that host's Cyclone XML). Installed as /etc/hapnet/analyzer.yaml. Paths are relative
# to this file; units are SI.
# No scenario file on this host: the phase labels come with the master's telemetry, and the
# actuator angles are given here (those of deploy/scenarios/paper.yaml; or scenario: FILE).
angles_deg: [-100, 25, 70, 110, 150]
dds:
  domain: 0                   # the same as the nodes'
  topic_prefix: hapnet_       # the same as the nodes'
  config_file: cyclonedds-analyzer-host.xml   # interface and peer addresses of this host
  security:
    enabled: true             # DDS Security, as on the nodes
    directory: security       # credentials from ../security/make-credentials.sh --out <this>
    identity: analyzer        # may only read both nodes' telemetry and publish the modes
floors:
  position_m: 1.0e-9          # position mode indices below this norm are written as nan [m]
  force_N: 0.05               # force mode indices below this norm are written as nan [N]
output:
  recording: ""               # paired master/slave recording CSV ("": none)
  modes: ""                   # per-sample modes CSV ("": none)
duration_s: 0                 # 0: run until SIGINT/SIGTERM
idle_stop_s: 0                # stop this long after the master goes quiet [s] (0: never)
status_interval_s: 1.0        # status line period [s] (0: none)
pairing_wait_s: 5.0           # a master cycle with no later slave cycle waits until the master's stream is this far past it [s]:
                              # above the nodes' 3 s of telemetry history, which a slave host cut off from this one
                              # retransmits once its link is back
max_pair_skew_s: 0.1          # no pair when the nearest slave sample is further off [s] (outage)
