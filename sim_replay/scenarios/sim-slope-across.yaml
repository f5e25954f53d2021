# hexforce-sim: 10 s standing on a 10 deg slope rising across the body (along y)
# (docs/physics.md), mu 0.5 from the configuration; friction is about the
# ground's normal. Target from issue 13: slip <= 1 mm over 10 s.
name: slope-across
gait: stand
duration: 10
settle: 1
slope: 10                      # deg
slope_heading: 90              # deg: rising along y
targets:
  fallen: <= 0
  slip_max: <= 1               # mm
  daemon_running: ">= 1"
  daemon_not_running: <= 0
