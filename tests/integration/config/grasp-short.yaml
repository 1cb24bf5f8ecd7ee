# paper.yaml with a short free motion and one long grasp, for runs of a few seconds: 2 s in the
# air, then a grasp held to the end (7 s in all, longer than test_pair_10khz.py's run, so the
# master's --duration ends it), which gives about 2 s of steady grasp. See docs/scenarios.md.
base: ../../../deploy/scenarios/paper.yaml
name: paper-grasp-short
description: >-
  The paper scenario's hand and ball; open and close once in the air, then grasp and hold.
phases:
  - label: free         # open and close the hand once in the air
    duration_s: 2.0
    oscillation: {grasp_m: 0.006, cycles: 1}
  - label: grasp        # close on the ball and hold
    duration_s: 5.0
    grasp_m: 0.021
    transition_s: 1.0
