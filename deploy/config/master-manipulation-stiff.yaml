# hapnet-master as master.yaml, with the law in the modal space as in
# ../scenarios/paper-manipulation-stiff.yaml (docs/control.md, "Control in the modal space").
# The node's own control.modal_space: a node on real drives (backend can) sets it the same way.
# Both nodes of a pair need the same modal_space. Units are SI.
base: master.yaml
control:
  modal_space:
    a1: {kp_per_s2: 4.0e4, kv_per_s: 400.0}   # stiff manipulation: 200 rad/s
    b1: {kp_per_s2: 4.0e4, kv_per_s: 400.0}
    a2: {role: position}                       # deformation: the slave follows, the master
    b2: {role: position}                       # feels nothing of it
