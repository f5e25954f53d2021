# The paper robot of paper-hexapod-ak80.yaml with three kinds of drive,
# two on each leg's bus: the femurs' and knees' RobStride RS03 (29-bit
# identifiers) everywhere; the hips of legs 1-3 AK80-9 in MIT mode (11-bit,
# replies on master id 0), those of legs 4-6 Damiao DM-J8009 (11-bit, CAN
# id 1 answering on master id 17). 11- and 29-bit frames never meet, so
# one bus carries both. A robot built from the drives at hand. Emulated and
# simulated, not run on hardware. Everything else as paper-hexapod.yaml.
#
# Units SI (m, rad, N, N m, kg). Body frame: origin at the centre of gravity,
# x forward, y left, z up. Every key is optional; absent keys keep these
# values. Unknown keys are errors.
name: paper-hexapod-mixed

body:
  a: 0.25          # half-width: left hips at y = +a, right hips at y = -a
  b: 0.61          # length: front hips at x = +b/2, rear at -b/2, middle at 0

leg:               # applies to all six legs
  l1: 0.05         # femur pitch joint below the hip yaw joint
  l2: 0.20         # femur
  l3: 0.30         # tibia
  knee: up         # IK branch: up (q3 > 0, default) or down
  joint_min: [-1.5708, -1.5708, 0.0]    # hip yaw, femur, knee (rad)
  joint_max: [ 1.5708,  1.5708, 3.1416]
  tau_max: [18, 18, 18]                  # AK80-9 peak torque (N m)
  femur_mass: 0    # kg; with tibia_mass, gives p (leg weight); 0: p = 0
  tibia_mass: 0
  joint_friction: 0  # N m per joint, fed forward along its velocity target; 0: none

# Per-leg overrides (optional): hip position and mount angle, limits.
# Leg numbers: 1 left-middle, 2 right-front, 3 right-rear, 4 right-middle,
# 5 left-front, 6 left-rear. `yaw` defaults to the hip's bearing.
# legs:
#   - leg: 2
#     hip: [0.305, -0.25, 0.0]
#     yaw: -0.6865
#     tau_max: [10, 12, 10]

contact:
  mu: 0.5          # Coulomb friction (the paper's table is garbled: 0.05 or 0.5)
  friction: cone       # exact QP: the cone (a pyramid refined where it binds), or pyramid (fixed)
  pyramid_facets: 4    # exact QP: inscribed pyramid facets (4 = the paper's eq. 9)
  fz_max: null     # optional normal force limit per foot (N)

objective:
  weights: identity    # identity (Q = I, the paper) or torque (Q = J q J^T)
  q: [1, 1, 1]         # diagonal of q_j for the torque weights

solver:
  method: auto     # auto: reduced where it applies and is feasible, else qp
                   # (pinv: a baseline for comparisons, no friction: not for a robot)

gravity: 9.81

# --- motors: which drive turns each joint (drivers/joint_map.h) -------------
# At 500 Hz per bus: an MIT command and reply (250 bits; Damiao's 8-byte
# feedback: 270) and two RobStride commands and feedbacks (320 bits each),
# 45 to 46 % of 1 Mbit/s
# (hexforce-motor budget 500). Motor position
# m = direction * gear_ratio * q + zero_offset.
can:
  bitrate: 1000000
  master_id: 0       # MIT replies come from this id (a Damiao hip: its own, master_id)
joints:
  - {leg: 1, joint: 1, interface: can0, id: 1, protocol: mit, model: AK80-9, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 1, joint: 2, interface: can0, id: 2, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 1, joint: 3, interface: can0, id: 3, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 2, joint: 1, interface: can1, id: 1, protocol: mit, model: AK80-9, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 2, joint: 2, interface: can1, id: 2, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 2, joint: 3, interface: can1, id: 3, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 3, joint: 1, interface: can2, id: 1, protocol: mit, model: AK80-9, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 3, joint: 2, interface: can2, id: 2, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 3, joint: 3, interface: can2, id: 3, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 4, joint: 1, interface: can3, id: 1, master_id: 17, protocol: damiao, model: DM-J8009, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 4, joint: 2, interface: can3, id: 2, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 4, joint: 3, interface: can3, id: 3, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 5, joint: 1, interface: can4, id: 1, master_id: 17, protocol: damiao, model: DM-J8009, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 5, joint: 2, interface: can4, id: 2, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 5, joint: 3, interface: can4, id: 3, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 6, joint: 1, interface: can5, id: 1, master_id: 17, protocol: damiao, model: DM-J8009, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 6, joint: 2, interface: can5, id: 2, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
  - {leg: 6, joint: 3, interface: can5, id: 3, protocol: robstride, model: RS03, direction: 1, zero_offset: 0.0, gear_ratio: 1.0}
