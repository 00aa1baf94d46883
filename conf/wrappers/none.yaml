# No wrappers: the env as gymnasium.make gives it (random initial state).
