# hexforce-sim: 1 s standing, then the paper's crawl on its 3.5 m circle at
# 0.04 m/s (it starts at that speed, as the paper's does), 3 gait cycles of
# 22 tp (docs/physics.md). Targets from issue 13; the distance travelled
# within 5 % of the plan's (0.04 m/s x 13.4 s = 0.536 m).
name: crawl
gait: crawl
warmup: 1
duration: 14.4
settle: 1
targets:
  landing_error_max: <= 0.5        # mm: each swing foot from its target at touchdown (issue 30)
  fallen: <= 0
  height_error_max: <= 10      # mm
  tilt_max: <= 2               # deg
  slip_max: <= 2               # mm per stance
  force_error_rms: <= 5        # N: measured contact force against the commanded
  tau_ratio_max: <= 1
  distance_ratio: ">= 0.95"
  force_feet_per_period: ">= 3"   # force fidelity judged on three stance feet or more a period
  daemon_running: ">= 1"
  daemon_not_running: <= 0
