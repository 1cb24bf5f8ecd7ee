# grasp-short.yaml at 1 kHz, the rate of the multi-process fault runs (test_faults.py,
# deploy/faults.py), for the lockstep simulation's loss tests (test_bilateral.cpp).
base: grasp-short.yaml
name: paper-grasp-short-1khz
rate_hz: 1000
