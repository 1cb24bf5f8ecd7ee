# paper.yaml with the law run in the modal space (control.modal_space, docs/control.md) and
# every mode at the per-axis gains of Table 1: the same currents as paper.yaml to rounding.
# The baseline of the three modal settings (docs/control.md, "Control in the modal space").
base: paper.yaml
name: paper-modal-per-axis
description: The paper scenario, the law per DFS mode at the per-axis gains (equal to paper.yaml).
control:
  modal_space:
    a0: {role: bilateral, kp_per_s2: 1.0e4, kv_per_s: 200.0, kf_m_per_s2_N: 1.0}
    a1: {role: bilateral, kp_per_s2: 1.0e4, kv_per_s: 200.0, kf_m_per_s2_N: 1.0}
    b1: {role: bilateral, kp_per_s2: 1.0e4, kv_per_s: 200.0, kf_m_per_s2_N: 1.0}
    a2: {role: bilateral, kp_per_s2: 1.0e4, kv_per_s: 200.0, kf_m_per_s2_N: 1.0}
    b2: {role: bilateral, kp_per_s2: 1.0e4, kv_per_s: 200.0, kf_m_per_s2_N: 1.0}
