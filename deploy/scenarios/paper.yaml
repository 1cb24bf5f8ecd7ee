# The experiment of Section 5 of Shimono, Hatta and Motoi (2013), compressed in time.
# The paper's run: grasp twice (25-30 s, 35-40 s) with free motion between (30-35 s),
# horizontal manipulation twice while grasping (40-60 s), vertical manipulation (60-70 s).
# Here the same sequence takes 23 s, preceded by free motion and followed by the release.
# Every key is documented in docs/scenarios.md. Units are SI.
name: paper
description: >-
  Five-finger non-uniform hand grasping a rubber ball: free motion, grasp twice,
  horizontal manipulation twice, vertical manipulation, release.
rate_hz: 10000          # control rate, Table 1 (0.1 ms)
substeps: 1             # plant integration substeps per control period (1 at 10 kHz: docs/simulation.md)
# Thumb below, four fingers above: a non-uniform layout (DFS needs no symmetry).
angles_deg: [-100, 25, 70, 110, 150]
initial_grasp_m: 0.004  # the hand starts slightly closed (fingertip travel from fully open)

control:                # Table 1
  nominal_mass_kg: 0.5
  nominal_force_constant_N_per_A: 33.0
  kp_per_s2: 1.0e4
  kv_per_s: 200.0
  kf_m_per_s2_N: 1.0
  dob_cutoff_rad_s: 600.0
  rfob_cutoff_rad_s: 600.0
  velocity_cutoff_rad_s: 20000.0
  current_limit_A: 10.0
  rfob_friction:        # identified friction, slightly off the true values below
    coulomb_N: 0.18
    viscous_N_s_per_m: 0.9

motor:                  # the true plant: mass and force constant differ from nominal
  mass_kg: 0.55
  force_constant_N_per_A: 31.5
  coulomb_friction_N: 0.2
  viscous_friction_N_s_per_m: 1.0
  encoder_resolution_m: 1.0e-8

hand:                   # operator's fingertips: spring-damper to the intent
  stiffness_N_per_m: 300.0
  damping_N_s_per_m: 4.0
  finger_scale: [1.0, 1.003, 0.998, 1.0, 1.002]  # small natural differences between fingers
  # Once the grasp passes the onset, the fingers press unequally: thumb and middle finger hard,
  # ring and little finger lightly.
  squeeze_onset_m: 0.013
  squeeze_weight: [1.4, 1.0, 1.2, 0.8, 0.7]
  # A human hand tightens its grip with the load (grip-load coupling, Flanagan and Wing 1995);
  # the load on the sprung stand grows with the displacement and peaks where the manipulation
  # changes direction. The extra grip is internal: the fingers that press hard press harder,
  # the light ones relax, the net grasp and push stay as they are (docs/scenarios.md).
  grip_load_m_per_m: 1.0
  grip_load_weight: [1.4, 1.0, 1.2, 0.8, 0.7]
  grip_load_internal: true
  # Per-finger lags (finger_lag_s) stay 0: they do not produce the finding (docs/scenarios.md).

ball:                   # rubber ball on a compliant stand
  gap_m: 0.015          # fingertip travel from fully open to the ball surface
  contact_stiffness: 6000.0       # Hertz-like: 1.2 N at 3.4 mm indentation
  contact_exponent: 1.5
  contact_damping_s_per_m: 0.5
  mass_kg: 0.05
  stand_stiffness_N_per_m: 150.0
  stand_damping_N_s_per_m: 3.0

link:                   # the paper's delay is negligible
  delay_s: 0.0
  jitter_s: 0.0
  loss_rate: 0.0

phases:
  - label: free         # open and close the hand twice in the air
    duration_s: 3.0
    oscillation: {grasp_m: 0.006, cycles: 2}
  - label: grasp        # close on the ball and hold
    duration_s: 3.0
    grasp_m: 0.021
    transition_s: 1.0
  - label: free         # let go, open and close once in the air
    duration_s: 3.0
    grasp_m: 0.004
    transition_s: 1.0
    oscillation: {grasp_m: 0.004, cycles: 1}
  - label: grasp        # grasp again and keep holding
    duration_s: 3.0
    grasp_m: 0.021
    transition_s: 1.0
  - label: horizontal   # move the grasped ball left and right, twice
    duration_s: 6.0
    oscillation: {horizontal_m: 0.006, cycles: 2}
  - label: vertical     # move it up and down once
    duration_s: 3.0
    oscillation: {vertical_m: 0.006, cycles: 1}
  - label: release
    duration_s: 2.0
    grasp_m: 0.003
    transition_s: 1.5
