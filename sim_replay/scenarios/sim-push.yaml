# hexforce-sim: a 60 N lateral push for 0.2 s while standing, and again
# while walking (docs/physics.md). Targets from issue 13: back within 5 mm
# and 1 deg of the plan 1 s after each push (and for 0.5 s more), no fall.
# The pushes must show: 12 N s on 25.5 kg against the 2 Hz body loop moves
# the body over 5 mm.
name: push
gait: transitions
warmup: 4                      # s: the standing push and its recovery first
walks: 1
walk_cycles: 1.5
ease: 1.5
pause: 2
settle: 1
pushes:
  - {at: 2.0, force: 60, direction: 90, for: 0.2}     # standing (the walk starts at 4 s)
  - {at: 7.6, force: 60, direction: 90, for: 0.2}     # walking, in the tripod 4-5-6
targets:
  landing_error_max: <= 0.5        # mm: each swing foot from its target at touchdown (issue 30)
  contact_step_switch_max: <= 5    # N: every switch's largest one-period change (issue 30)
  fallen: <= 0
  push_recovered_error_max: <= 5     # mm
  push_recovered_tilt_max: <= 1      # deg
  push_displaced_max: ">= 5"         # mm
  daemon_running: ">= 1"
  daemon_not_running: <= 0
