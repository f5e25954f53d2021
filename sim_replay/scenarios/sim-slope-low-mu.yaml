# hexforce-sim: 10 s standing on a 10 deg slope rising along the body's x
# at mu 0.25 (docs/physics.md): tan 10 deg = 0.18 of the weight along the
# slope, inside the cone (0.25) but at the edge of the 4-facet pyramid
# (0.25 cos 45 deg = 0.177). Target from issue 30: it stands (the pyramid
# went SAFE in 0.06 s and the robot fell; its negative control in
# tests/physics/test_physics.py).
name: slope-low-mu
gait: stand
duration: 10
settle: 1
slope: 10                      # deg
slope_heading: 0               # deg: rising along x
mu: 0.25                       # the ground's, and the daemon's contact.mu
targets:
  fallen: <= 0
  slip_max: <= 1               # mm
  daemon_running: ">= 1"
  daemon_not_running: <= 0
