# hexforce-sim: six-leg stand -> 1.5 cycles of the tripod gait -> six-leg
# stand: one walk of sim-transitions.yaml (8.6 s), with the crawl's
# targets. The physics run on vcan in tests/vm takes this one: MuJoCo runs
# ~15x slower in the TCG guest than here (docs/physics.md). The jolt at the
# switches is judged by sim-transitions.yaml: this walk's phases are too
# calm (0.15 m/s^2 at most) for 1.5 x of them to be a bound (0.29 m/s^2 at
# a tripod's landing, as in the transitions: 1.9 x).
name: walk
gait: transitions
warmup: 1
walks: 1
walk_cycles: 1.5
ease: 1.5                      # s
pause: 1                       # s
settle: 1
targets:
  landing_error_max: <= 0.5        # mm: each swing foot from its target at touchdown (issue 30)
  contact_step_switch_max: <= 5    # N: every switch's largest one-period change (issue 30)
  fallen: <= 0
  switches: ">= 7"             # unloading, lift-off and landing of three steps, the stand
  height_error_max: <= 10      # mm
  tilt_max: <= 2               # deg
  slip_max: <= 2               # mm per stance
  force_error_rms: <= 5        # N
  force_feet_per_period: ">= 3"
  distance_ratio: ">= 0.95"
  tau_ratio_max: <= 1
  daemon_running: ">= 1"
  daemon_not_running: <= 0
