# deploy/config/analyzer.yaml for the short grasp scenario (analyzer configs have no base:).
# Paths are relative to this file. No scenario file: its angles are given, and the phase labels
# come with the master's telemetry (the tests check them in the recording and the summary).
angles_deg: [-100, 25, 70, 110, 150]
dds:
  domain: 0
  topic_prefix: hapnet_
  config_file: cyclonedds-observer.xml   # receive thread at normal priority (see there)
floors:
  position_m: 1.0e-9
  force_N: 0.05
output:
  recording: ""
  modes: ""
duration_s: 0
idle_stop_s: 0
status_interval_s: 1.0
pairing_wait_s: 2.0
max_pair_skew_s: 0.1
