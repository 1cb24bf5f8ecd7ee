# paper.yaml with a soft, force-faithful grasp (control.modal_space, docs/control.md): the
# grasping mode a0 gets a quarter of the position gain (50 rad/s, critically damped) and twice
# the force gain, so the operator feels the grasp force more faithfully and the slave yields to
# the ball; the manipulation and deformation modes keep Table 1. Units are SI.
base: paper.yaml
name: paper-grasp-soft
description: The paper scenario with a soft, force-faithful grasp mode a0.
control:
  modal_space:
    a0: {kp_per_s2: 2500.0, kv_per_s: 100.0, kf_m_per_s2_N: 2.0}
