# hapnet-slave as slave.yaml, with deadband coding of the samples sent to the peer
# (docs/deadband.md): about 220 of 10 000 samples a second go out, the rest the peer
# reconstructs. Both nodes of a pair need the same deadband. Units are SI.
base: slave.yaml
link:
  deadband:
    enabled: true
    fraction: {position: 0.0, velocity: 0.1, force: 0.1}   # Weber fractions k
    floor: {position_m: 1.0e-6, velocity_m_per_s: 1.0e-3, force_N: 0.05}
    space: axes               # axes | modes (judged on the DFS modes of x, v and f)
    reconstruction: predict   # hold | predict (position along the velocity sent with it)
    keepalive_hz: 200         # at least 2 / watchdog.peer_timeout_s
