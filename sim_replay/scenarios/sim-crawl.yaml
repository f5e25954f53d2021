# hexforce-sim: 1 s standing, then the paper's crawl on its 3.5 m circle at
# 0.04 m/s, 3 gait cycles of 22 tp (docs/physics.md), then its stop and 1 s
# standing. As a robot's planner walks it: into the first double support
# from the stand and out of the last into six legs, the speed and the
# height's swing eased in and out over 1.5 s (`gait: crawl`, the paper's,
# starts at full speed from its first tripod: a force step of 91.6 N and a
# jolt of 16.7 x the walk's; `--ease 0`, the start stepped, is the jolt's
# negative control: 2.9 x, and the robot falls). Targets
# from issue 13 and issue 30; the distance travelled within 5 % of the
# plan's (0.468 m, with the easing).
name: crawl
gait: transitions
warmup: 1
walks: 1
walk_cycles: 3
ease: 1.5
pause: 1
duration: 15.2
settle: 1
targets:
  landing_error_max: <= 0.5        # mm: each swing foot from its target at touchdown (issue 30)
  contact_step_switch_max: <= 5    # N: every switch's largest one-period change (issue 30)
  accel_switch_ratio: <= 1.5       # the body's unplanned acceleration at a switch against a phase's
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
