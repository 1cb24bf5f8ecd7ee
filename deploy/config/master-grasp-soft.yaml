# hapnet-master as master.yaml, with the law in the modal space as in
# ../scenarios/paper-grasp-soft.yaml (docs/control.md, "Control in the modal space").
# The node's own control.modal_space: a node on real drives (backend can) sets it the same way.
# Both nodes of a pair need the same modal_space. Units are SI.
base: master.yaml
control:
  modal_space:
    a0: {kp_per_s2: 2500.0, kv_per_s: 100.0, kf_m_per_s2_N: 2.0}   # soft, force-faithful grasp
