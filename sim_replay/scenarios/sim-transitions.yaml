# hexforce-sim: six-leg stand -> tripod gait -> six-leg stand, twice
# (docs/physics.md). Each walk starts from the stand into the double
# support that unloads one tripod (at delta = 1 no force changes: the
# latch), eases the body's speed in and out over 1.5 s, walks 1.5 gait
# cycles and stops as a tripod lands; the landed tripod then takes its
# share over load_ramp (loading: docs/design.md section 3.2) before all
# six stand. Target from issue 13: no unplanned body
# acceleration at a switch beyond 1.5 x the largest within a phase.
name: transitions
gait: transitions
warmup: 1
walks: 2
walk_cycles: 1.5
ease: 1.5                      # s
pause: 2                       # s standing after each walk
load_ramp: 0.4                 # s: the landed tripod loads (lambda 0 -> 1), then six legs
settle: 1
targets:
  landing_error_max: <= 0.5        # mm: each swing foot from its target at touchdown (issue 30)
  contact_step_switch_max: <= 5    # N: every switch's largest one-period change (issue 30)
  fallen: <= 0
  accel_switch_ratio: <= 1.5
  contact_step_stop_max: <= 5  # N: a stop's switches (landing, the ramp's end), issue 30
  switches: ">= 12"            # the stands, unloadings, lift-offs and landings of two walks
  height_error_max: <= 10      # mm
  tilt_max: <= 2               # deg
  slip_max: <= 2               # mm per stance
  force_error_rms: <= 5        # N
  tau_ratio_max: <= 1
  daemon_running: ">= 1"
  daemon_not_running: <= 0
