/*
 * drive_emu.h: the joint map's 18 drives as the robot's side of the bus
 * would answer (the replay's emulation; the physics simulator builds on
 * it). The frame layouts and CAN ids are the drivers' own
 * (drivers/mit_frame.h, drivers/cia402_frame.h).
 *
 *   MIT      a reply to every command and to enter-motor-mode (FC): the
 *            commanded position and torque, velocity 0 (6 or 8 bytes as
 *            the joint map says); exit and zero get no reply.
 *   CiA 402  NMT (start, pre-operational, stop, resets), SDO downloads
 *            acknowledged (0x6060 kept), the statusword state machine
 *            driven by the controlword of each RPDO1, TPDO1 (statusword,
 *            position) and TPDO2 (velocity 0, the commanded torque) at
 *            every SYNC, a heartbeat a call of DEMU_Heartbeats.
 *   RobStride a feedback frame (29-bit id) to every frame to it: the
 *            commanded position and torque, velocity 0; running once
 *            enabled, reset after a stop (or its injected fault).
 *   Damiao   a feedback frame on its master id to every command and
 *            special: enabled after FC, disabled after FD, an injected
 *            fault until FB; register reads and writes (0x7FF) answered,
 *            its PMAX, VMAX, TMAX its model's (dm_range, a test may
 *            change them).
 *
 * Positions follow the world: DEMU_SetJointPosition (joint side, as the
 * leg model counts), converted with the joint map's direction, gear and
 * offset. Faults on request: a muted drive answers nothing; an injected
 * CiA 402 fault holds until a fault reset. Pure: no I/O, no allocation.
 */
#ifndef HEXFORCE_SIM_REPLAY_DRIVE_EMU_H
#define HEXFORCE_SIM_REPLAY_DRIVE_EMU_H

#include <stdint.h>

#include "drivers/joint_map.h"

/* A CiA 402 drive as the emulation keeps it. */
typedef struct {
  uint8_t nmt;          /* CIA_STATE_*: pre-operational after power-on */
  uint16_t statusword;  /* CIA_SW_* */
  uint16_t controlword; /* the last one received */
  int16_t torque;       /* per mille, as commanded */
  int mode;             /* 0x6060 as written */
} demu_cia_drive;

typedef struct {
  const jm_map *map;
  demu_cia_drive cia[JM_MOTORS];
  double joint_q[JM_MOTORS];   /* rad, joint side: what the drives report */
  int muted[JM_MOTORS];        /* answers nothing, sends no heartbeat */
  int fault_pending[JM_MOTORS];/* CiA 402: fault at the next RPDO1 */
  /* physical drives (DEMU_SetMeasured): replies carry the measured state,
   * and DEMU_JointTorque applies the last command to it */
  int physical;
  double joint_qd[JM_MOTORS], joint_tau[JM_MOTORS];   /* measured, joint side */
  int mit_on[JM_MOTORS];       /* MIT: in motor mode (FC), not since FD; RobStride: running
                                * (enabled), not since a stop or a fault */
  unsigned rs_faults[JM_MOTORS];  /* RobStride: the fault bits it reports (an injected fault) */
  unsigned dm_fault[JM_MOTORS];   /* Damiao: the fault state it reports, 0 none */
  uint32_t dm_timeout[JM_MOTORS], dm_ctrl_mode[JM_MOTORS];   /* Damiao: registers 9, 10 as written */
  float dm_range[JM_MOTORS][3];   /* Damiao: PMAX, VMAX, TMAX (registers 21..23) */
  motor_setpoint command[JM_MOTORS];   /* the last command, motor side */
  int commanded[JM_MOTORS];    /* a command since DEMU_ClearCommanded */
} demu;

/* Every drive powered on: CiA 402 pre-operational, switch on disabled.
 * Returns 0, or -1 if a motor's protocol has no emulation. */
int DEMU_Init(demu *e, const jm_map *map);

/* The joint angle motor m reports from now on (rad, joint side). */
void DEMU_SetJointPosition(demu *e, int m, double q);

/* Motor m stops answering (muted 1) or answers again (0). */
void DEMU_Mute(demu *e, int m, int muted);

/* CiA 402 motor m drops to fault (statusword 0x0008) at its next RPDO1,
 * and stays there until the host sends a fault reset; a RobStride one
 * reports over-temperature and stops at its next command, until a stop
 * that clears faults; a Damiao one the same, until a clear error (FB). Returns 0, or -1 for a motor whose protocol has no
 * such state. */
int DEMU_InjectFault(demu *e, int m);

/* The drives' answers on `bus` to frame `in`, appended to out[0..max).
 * Returns the number written (answers that do not fit are dropped). */
int DEMU_Receive(demu *e, int bus, const hf_can_frame *in, hf_can_frame *out, int max);

/* The most answers one frame on `bus` can get (a SYNC: two PDOs from each
 * CiA 402 drive; a command: one MIT reply): the room to leave in `out`
 * before the next DEMU_Receive, so that no drive goes silent for want of
 * it. */
int DEMU_MaxAnswers(const demu *e, int bus);

/* From now on the drives report the measured state (joint side: rad,
 * rad/s, N m) set here each step, instead of echoing their commands. */
void DEMU_SetMeasured(demu *e, int m, double q, double qd, double tau);

/* The joint torque drive m applies at joint state (q, qd) from its last
 * command, as the drive would: MIT clamp(Kp (p - q) + Kd (v - qd) + tau_ff,
 * command range) in motor mode, else 0; CiA 402 the target torque in
 * operation enabled, else 0. Motor side through the joint map (direction,
 * gear ratio, offset). */
double DEMU_JointTorque(const demu *e, int m, double q, double qd);

/* Drive m applies torque: MIT in motor mode, CiA 402 in operation enabled. */
int DEMU_Applying(const demu *e, int m);

/* Every drive applies torque (DEMU_Applying): the robot is ready to walk. */
int DEMU_AllApplying(const demu *e);

/* Every drive has been commanded since the last DEMU_ClearCommanded (a
 * complete set of setpoints: the lockstep clock). */
int DEMU_AllCommanded(const demu *e);
void DEMU_ClearCommanded(demu *e);

/* One heartbeat of every CiA 402 drive on `bus` that is not muted.
 * Returns the number written. */
int DEMU_Heartbeats(const demu *e, int bus, hf_can_frame *out, int max);

#endif
