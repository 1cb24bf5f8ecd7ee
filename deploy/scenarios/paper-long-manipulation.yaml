# The paper scenario's grasp followed by 20 s of horizontal manipulation (8 strokes of 2.5 s
# each way): long enough to compare the first and the last 5 s of one kind of phase, at the same
# point of the stroke. The boundedness check of the delay compensation (docs/control.md,
# "Transparency under delay") runs it at 200 ms one-way.
base: paper.yaml
name: paper-long-manipulation
description: >-
  Free motion, a grasp of the rubber ball, then 20 s of left-right manipulation.
phases:
  - label: free
    duration_s: 3.0
    oscillation: {grasp_m: 0.006, cycles: 2}
  - label: grasp
    duration_s: 3.0
    grasp_m: 0.021
    transition_s: 1.0
  - label: horizontal
    duration_s: 20.0
    oscillation: {horizontal_m: 0.006, cycles: 8}
