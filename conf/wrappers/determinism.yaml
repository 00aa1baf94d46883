# DeterministicReset: the same initial state every episode (the paper removed initial-state randomization).
determinism:
  enabled: true
