# paper.yaml with a stiff ball: the same hand and motion, a ball 30 times stiffer.
base: paper.yaml
name: paper-stiff-ball
description: The paper scenario with a stiff ball in place of the rubber one.
ball:
  contact_stiffness: 420000.0     # 1.2 N at 0.2 mm indentation
  contact_damping_s_per_m: 0.2
