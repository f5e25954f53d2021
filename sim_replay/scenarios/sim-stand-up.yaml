# hexforce-sim: a robot's power-up (docs/physics.md): resting on its belly,
# legs out flat, it puts its feet down in swing, loads them while the load
# it asks of them rises from nothing to the whole weight (the belly
# carrying the rest), lifts the body to the stand's height and stands.
name: stand-up
gait: stand
stand_up: 6                    # s: 1.8 reaching, 1.8 loading, 2.4 lifting
reach: 0.25                    # m: feet reachable from the belly (the paper's 0.10 are not)
duration: 9
settle: 0.1                    # s: the power-up (the drives enabled on the first body state) before
targets:
  landing_error_max: <= 0.5        # mm: each swing foot from its target at touchdown (issue 30)
  fallen: <= 0
  slip_max: <= 2               # mm
  contact_step_switch_max: <= 5    # N: at the feet's touchdown
  contact_step_phase_max: <= 5     # N: everywhere else
  accel_phase_max: <= 0.36         # m/s^2: 1.5 x the walks' largest within a phase (0.24, sim-transitions)
  daemon_running: ">= 1"
  daemon_not_running: <= 0
