# hexforce-sim: 10 s standing on a 10 deg slope rising along the body's x
# at mu 0.25 (docs/physics.md): tan 10 deg = 0.1763 of the weight along
# the slope, well inside the cone (0.25), at the very edge of the 4-facet
# pyramid (0.25 cos 45 deg = 0.1768: the body controller's corrections use
# up its 0.25 % margin). Target from issue 30: it stands (on the pyramid
# the daemon goes SAFE and the robot falls: the negative control in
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
