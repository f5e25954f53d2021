# hexforce-sim: 10 s standing on a 10 deg slope rising along the body's x
# (docs/physics.md), mu 0.5 from the configuration; friction is about the
# ground's normal. Target from issue 13: slip <= 1 mm over 10 s.
name: slope-along
gait: stand
duration: 10
settle: 1
slope: 10                      # deg
slope_heading: 0               # deg: rising along x
targets:
  fallen: <= 0
  slip_max: <= 1               # mm
  daemon_running: ">= 1"
  daemon_not_running: <= 0
