# hexforce-sim: a robot's whole session (docs/physics.md): power-up on
# its belly, stand up, a walk of the transitions (six legs, 1.5 cycles of
# the tripod gait, six legs: its stop loads the landed tripod), sit down,
# rest.
name: session
gait: transitions
reach: 0.25                    # m: feet reachable from the belly (the paper's 0.10 are not)
stand_up: 6                    # s: 1.8 reaching, 1.8 loading, 2.4 lifting
warmup: 1
walks: 1
walk_cycles: 1.5
ease: 1.5
pause: 2
sit_down: 11                   # s: 4.4 lowering, 3.3 unloading, 3.3 folding
settle: 0.1                    # s: the power-up before
targets:
  landing_error_max: <= 0.5        # mm: each swing foot from its target at touchdown (issue 30)
  contact_step_switch_max: <= 5    # N: every switch's largest one-period change (issue 30)
  fallen: <= 0
  slip_max: <= 2               # mm
  contact_step_stop_max: <= 5      # N: the standing switches (touchdown, the stop, lift-off)
  contact_step_phase_max: <= 5     # N: within every phase
  accel_phase_max: <= 0.36         # m/s^2: 1.5 x the walks' largest within a phase (0.24, sim-transitions)
  daemon_running: ">= 1"
  daemon_not_running: <= 0
  daemon_disabled: ">= 1"          # the power-down: DISABLE once the body rests, and IDLE
