# paper.yaml with stiff manipulation (control.modal_space, docs/control.md): the manipulation
# modes a1 and b1 get four times the position gain (200 rad/s, critically damped), and the
# deformation modes a2 and b2 are position only: the slave follows the master's fingers there,
# but their force is kept from the operator's hand. Units are SI.
base: paper.yaml
name: paper-manipulation-stiff
description: The paper scenario with stiff manipulation modes and the deformation force kept from the master.
control:
  modal_space:
    a1: {kp_per_s2: 4.0e4, kv_per_s: 400.0}
    b1: {kp_per_s2: 4.0e4, kv_per_s: 400.0}
    a2: {role: position}
    b2: {role: position}
