hexforced.yaml(5)

# NAME

hexforced.yaml - the robot model, joint map and daemon settings of hexforced

# SYNOPSIS

_/etc/hexforce/hexforced.yaml_ (hexforced), and the robot models under
_/usr/share/hexforce/config/_ (hexforce-solve, hexforce-crawl, hexforce-motor,
hexforce-replay)

# DESCRIPTION

One YAML file describes a hexapod for every hexforce command: its body and
legs (the model of the force distribution), the friction and the objective,
the motor that turns each joint and the bus it is on, and, for *hexforced*(8),
the *daemon:* section. Units are SI (m, rad, N, N m, kg); the body frame has
its origin at the centre of gravity, x forward, y left, z up. Every key is
optional: an absent key keeps the paper robot's value. An unknown key, a
value of the wrong type or out of its range is an error, reported as
_file:line: reason_, and the command exits 2.

*hexforced --check-config* loads and checks a file and prints the bus budget;
*hexforced --print-config* prints the effective configuration, which loads
back unchanged.

# SECTIONS

*name:* NAME
	A name for the robot, printed by the tools.

*body:* {*a:* M, *b:* M}
	Half-width (left hips at y = +a, right at -a) and length (front hips at
	x = +b/2, rear at -b/2, middle at 0).

*leg:* (all six legs)
	*l1*, *l2*, *l3*: the femur joint below the hip yaw joint, the femur and
	the tibia (m); *knee:* up or down (the inverse kinematics' branch);
	*joint_min*, *joint_max*: each joint's range (rad: hip yaw, femur, knee);
	*tau_max*: each joint's torque limit (N m); *femur_mass*, *tibia_mass*:
	the links' masses (kg) for the legs' own weight (0: none): the
	objective's p, and a torque fed forward to every joint to carry it;
	*joint_friction*: each joint's Coulomb friction (N m, as measured at
	bring-up; 0, the default: none), fed forward along the joint's velocity
	target so that a swing foot lands where it is sent.

*legs:* [{*leg:* N, ...}]
	Per-leg overrides of the above, and *hip:* [x, y, z] and *yaw:* (the
	mount angle; default the hip's bearing). Legs: 1 left-middle, 2
	right-front, 3 right-rear, 4 right-middle, 5 left-front, 6 left-rear.

*contact:*
	*mu:* Coulomb friction; *friction:* how the exact QP meets the friction
	cone: *cone* (the default: an inscribed pyramid refined where the
	optimum touches it, infeasible only when the cone of 0.995 mu is) or
	*pyramid* (the fixed pyramid: a baseline, it gives friction away);
	*pyramid_facets:* the facets of that pyramid, and the cone's first (4: the
	paper's); *fz_max:* a normal force limit per foot (N), or null.

*objective:*
	*weights:* identity (the paper's) or torque (the joints' torques
	weighted by *q:* [q1, q2, q3]).

*solver:*
	*method:* auto (the paper's reduced method where it applies and is
	feasible, else the exact QP), reduced, qp, or pinv (a baseline with no
	friction: not for a robot).

*gravity:* M/S2
	For the legs' own weight.

*can:* {*bitrate:* BIT/S, *master_id:* ID, *interfaces:* [NAME, ...]}
	*bitrate*: the buses' bit rate, 10000 to 1000000 (the link's own, set by
	ip-link(8) or systemd-networkd's [CAN] section; the bus budget is
	computed at it and the loop rate checked against it). *master_id*: the
	11-bit id MIT replies come from (0). *interfaces*: the CAN interfaces
	in the order the tools list them; when given, every joint's interface
	must be one of them (default: the joints' interfaces in the order they
	first appear).

*motor_models:* [{*name*, *p*, *v*, *kp*, *kd*, *t*}]
	Motors other than the built-in ones (the AK80-9 in MIT mode; RobStride
	RS00 to RS06, their manuals' ranges; Damiao DM-J4310, DM-J4340,
	DM-J6006, DM-J8006, DM-J8009, DM-J10010L, the vendor's defaults): each field but *name* is a [min,
	max] pair, the range the protocol's integers span for position (rad),
	velocity (rad/s), Kp (N m/rad), Kd (N m s/rad) and torque (N m), as the
	motor's firmware has them. A joint names its model with *model:*.

*joints:* [{*leg*, *joint*, *interface*, *id*, *protocol*, *model*, *direction*, *zero_offset*, *gear_ratio*, *reply_bytes*, *rated_torque*, *counts_per_rad*, *host_id*, *master_id*, *drive_timeout*}]
	The drive of each of the 18 joints, one entry each: *leg* (1 to 6) and
	*joint* (1 hip yaw, 2 femur, 3 knee); *interface* (e.g. can0); *id*, the
	drive's CAN id (MIT: 0 to 2047, not the master id; CiA 402: the node id,
	1 to 127; RobStride: 0 to 127; Damiao: 1 to 2046); *protocol*, *mit*
	(the default), *cia402* (cyclic synchronous torque), *robstride*
	(RobStride's private protocol in motion-control mode, 29-bit
	identifiers) or *damiao* (Damiao DM-J drives in MIT mode); *direction*, 1
	or -1, and *zero_offset* (rad) and *gear_ratio* (> 0, 1): the motor's
	position is direction x gear_ratio x q + zero_offset, q the joint
	angle. MIT, RobStride and Damiao: *model* (AK80-9, RS00 to RS06, a
	Damiao DM-J model, or a *motor_models* name). MIT only: *reply_bytes* (6, or 8 for firmware
	that adds the temperature and an error code). CiA 402 only:
	*rated_torque* (N m, the drive's 0x6076: torques travel in per mille of
	it) and *counts_per_rad* (the position encoder's counts per radian of
	the motor). RobStride only: *host_id* (253: the host's id in the
	frames, 0 to 255, not a motor's) and *drive_timeout* (0.1 s: the drive's
	own CAN timeout, written at enable: no command for that long and the
	drive stops itself; 0 off, at most 5 s). RobStride drives run at 1, 0.5,
	0.25 or 0.125 Mbit/s. Damiao only: *master_id* (the id the drive
	answers on, set in the drive: unique on the bus, not 0, no motor's id;
	without it a joint has the bus's *can.master_id*) and *drive_timeout*
	(0.1 s, written at enable, at most 60 s); its PMAX, VMAX and TMAX are
	read at enable and must be the model's. Damiao drives run at 1, 0.5,
	0.25, 0.2 or 0.125 Mbit/s. A bus carries one 11-bit protocol (MIT,
	CiA 402 or Damiao) and any number of RobStride drives beside it.
	*hexforced --check-config* refuses an id out of range or used twice on
	a bus, a torque limit above what the drive can apply, a bit rate the
	drive does not run at, and a bus over its budget.

*daemon:*
	Settings of *hexforced*(8) alone, each with its default:
	*rate_hz* (500: the loop, 10 to 2000 Hz), *publish_divisor* (1),
	*status_hz* (10), *input_timeout_ms* (50: no body state for longer is
	SAFE), *infeasible_cycles* (10), *motor_timeout_ms* (20),
	*bringup_timeout_ms* and *bringup_tries* (100, 3: CiA 402),
	*heartbeat_timeout_ms* (300), *state_file* (_$STATE_DIRECTORY/state_: the
	e-stop latch and the command counter across restarts; its directory is
	checked at start and by *--check-config* with a test write, and one that
	is missing, not a directory or not writable refuses the start, naming
	the path; *none*: e-stops need not survive a restart, said at every
	start and in the status's estop_recorded, -1), *torque_scale* (1: every
	joint's limit, in the force distribution and at the drives, is this x
	its tau_max, 0.001 to 1, for bring-up at reduced torque; the ceiling of a
	signed SET_TORQUE_SCALE, which is kept in the state file), *auto_enable* (false), *auto_recover*
	(false), *damping_kd* (1.0), *stance_kd* (0.5), *swing_kp* and *swing_kd*
	(30, 1.0), *quaternion_tolerance* (1e-3), *sched_priority* (50:
	SCHED_FIFO; 0 leaves the scheduler alone), *cpu* (-1: no affinity),
	*helper_cpu* (-1: the LCM, command gate, logger, bus keeper and publisher
	threads unpinned), *publisher_priority* (-1: the LCM publisher thread on
	SCHED_FIFO one below *sched_priority*; 0: the normal scheduler),
	*lock_memory* (true), *one_sendmmsg* (false: every bus's frames in one
	sendmmsg), *lcm_url* (_udpm://239.255.76.67:7667?ttl=0_),
	*command_key* (none: the key file, 64 hex digits, mode 0600, that signs
	ENABLE and CLEAR_FAULT), *allow_unauthenticated_commands* (false: never
	on a robot).

# FILES

_/etc/hexforce/hexforced.yaml_
	The daemon's configuration (a conffile of the package).

_/etc/hexforce/command.key_
	The key of signed commands (*hexforce-command --new-key*).

_/usr/share/hexforce/config/paper-hexapod.yaml_, _paper-hexapod-ak80.yaml_, _paper-hexapod-cia402.yaml_
	The paper robot (10 N m joints), the same with AK80-9 motors (MIT mode)
	and with CiA 402 drives.

_/usr/share/doc/hexforce/robot.md_
	Putting hexforce on a hexapod: the CAN links, the motors' ids, each
	joint's direction and zero, this file from measurements, a first stand.

_/usr/share/doc/hexforce/daemon.md_
	The daemon: every key of the *daemon:* section in full, the states and
	the fault policy, signed commands.

_/usr/share/doc/hexforce/examples/_
	systemd-networkd files that bring the CAN links up at boot.

# SEE ALSO

*hexforced*(8), *hexforce-command*(1), *hexforce-motor*(1), *hexforce-solve*(1),
ip-link(8), systemd.network(5), and _/usr/share/doc/hexforce/_ for every
key's full meaning.
