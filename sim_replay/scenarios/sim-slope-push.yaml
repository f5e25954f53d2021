# hexforce-sim: a 60 N push down a 10 deg slope (rising along the body's
# x) for 0.2 s at mu 0.5, standing (docs/physics.md): 43 N of weight along
# the slope, and what the body controller asks against the push (it keeps
# the horizontal force it asks within 0.35 mu of the vertical), about 0.36
# of the normal load: inside the cone (0.5), just outside the 4-facet
# pyramid (0.354 across its facets).
# Targets from issue 30 (the push's of issue 13): back within 5 mm and
# 1 deg of the plan 1 s after it, and for 0.5 s more, no fall.
name: slope-push
gait: stand
duration: 6
settle: 1
slope: 10                      # deg
slope_heading: 0               # deg: rising along x
mu: 0.5
pushes:
  - {at: 2.0, force: 60, direction: 180, for: 0.2}    # down the slope
targets:
  fallen: <= 0
  push_recovered_error_max: <= 5     # mm
  push_recovered_tilt_max: <= 1      # deg
  push_displaced_max: ">= 5"         # mm
  daemon_running: ">= 1"
  daemon_not_running: <= 0
