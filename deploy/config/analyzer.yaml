# hapnet-analyzer live on one machine (loopback). Paths are relative to this file.
scenario: ../scenarios/paper.yaml   # the angles (or give angles_deg: [...]); phase labels come with the master's telemetry
dds:
  domain: 0
  topic_prefix: hapnet_
  config_file: ../dds/cyclonedds-loopback.xml
floors:
  position_m: 1.0e-9          # position indices below this norm are nan
  force_N: 0.05               # force indices below this norm are nan
output:
  recording: ""               # recording CSV ("" = none); the demo sets it on the command line
  modes: ""                   # modes CSV ("" = none)
duration_s: 0                 # 0: until SIGINT/SIGTERM
idle_stop_s: 0                # stop this long after the master goes quiet (0 = never)
status_interval_s: 1.0
pairing_wait_s: 2.0           # a master cycle with no later slave cycle waits until the master's stream is this far past it [s]
max_pair_skew_s: 0.1          # no pair when the nearest slave cycle is further off [s] (outage)
history_batches: 250          # telemetry batches each reader holds (10 s at the nodes' 40 ms a batch); a full reader holds the nodes back, loses nothing
receive_priority: 0           # SCHED_FIFO of Cyclone's receive threads (0 = normal; see docs/nodes.md)
