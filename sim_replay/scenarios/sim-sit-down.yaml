# hexforce-sim: a robot's power-down (docs/physics.md): standing, it
# lowers its body onto its belly, unloads its feet while the belly takes
# the weight, lifts them in swing and lays its legs out flat, and rests, every
# leg in swing and nothing asked of the feet.
name: sit-down
gait: stand
reach: 0.25                    # m: feet reachable from the belly (the paper's 0.10 are not)
sit_down: 11                   # s: 4.4 lowering, 3.3 unloading, 3.3 folding
duration: 14                   # 2 s standing, the sit-down, 1 s resting
settle: 1
targets:
  fallen: <= 0
  slip_max: <= 2               # mm
  contact_step_switch_max: <= 5    # N: at the feet's lift-off
  contact_step_phase_max: <= 5     # N: everywhere else
  accel_phase_max: <= 0.36         # m/s^2: 1.5 x the walks' largest within a phase (0.24, sim-transitions)
  daemon_running: ">= 1"
  daemon_not_running: <= 0
  daemon_disabled: ">= 1"          # the power-down: DISABLE once the body rests, and IDLE
