# TargetStateActions: actions are target joint positions, PD-controlled (§5).
pd:
  enabled: true
