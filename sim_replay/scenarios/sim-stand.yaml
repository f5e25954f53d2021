# hexforce-sim: 10 s standing on six legs under gravity, on level ground
# (docs/physics.md). Targets from issue 13: height within 2 mm of the plan,
# roll and pitch within 0.5 deg, and the daemon RUNNING throughout.
name: stand
gait: stand
duration: 10
settle: 1
targets:
  fallen: <= 0
  height_error_max: <= 2       # mm
  tilt_max: <= 0.5             # deg
  tau_ratio_max: <= 1
  daemon_running: ">= 1"
  daemon_not_running: <= 0
