/*
 * drive_emu.c: the emulated drives (see drive_emu.h).
 */
#include <math.h>
#include <string.h>

#include "drivers/cia402_frame.h"
#include "drivers/damiao_frame.h"
#include "drivers/mit_frame.h"
#include "drivers/robstride_frame.h"
#include "sim_replay/world/drive_emu.h"

static const demu_cia_drive POWER_ON = {CIA_STATE_PRE_OPERATIONAL, CIA_SW_SWITCH_ON_DISABLED, 0, 0, 0};

void DEMU_SetJointPosition(demu *e, int m, double q)
{
  e->joint_q[m] = q;
}

void DEMU_Mute(demu *e, int m, int muted)
{
  e->muted[m] = muted;
}


/* Joint side to motor side: m = direction gear q + offset, t = direction tau / gear. */
static void joint_to_motor(const jm_motor *jm, const motor_feedback *joint, motor_feedback *motor)
{
  const double d = jm->direction, g = jm->gear_ratio;
  memset(motor, 0, sizeof *motor);
  motor->q = d * g * joint->q + jm->zero_offset;
  motor->qd = d * g * joint->qd;
  motor->tau = d * joint->tau / g;
}

/* The reply to an MIT command (or FC): position = the command's, velocity
 * 0 (mid-range), torque = the command's; exit and zero get none. */
static int mit_answer(demu *e, int m, uint32_t id, const hf_can_frame *cmd, hf_can_frame *reply,
                      int room)
{
  const jm_motor *jm = &e->map->motors[m];
  if (jm->motor.node_id != id || cmd->len != 8)
    return 0;
  mitf_command c;
  unsigned special = 0;
  const int kind = MITF_UnpackCommand(cmd, &c, &special);
  if (kind < 0)
    return 0;
  if (kind == 0) {
    e->mit_on[m] = special == MITF_ENTER ? 1 : special == MITF_EXIT ? 0 : e->mit_on[m];
    if (special != MITF_ENTER)
      return 0;
  } else {
    MITF_CommandToSetpoint(&jm->motor.mit, &c, &e->command[m]);
    e->commanded[m] = 1;
  }
  if (e->muted[m] || room < 1)
    return 0;   /* a muted drive still acts on its commands; it does not answer */
  if (e->physical) {   /* the measured state, motor side */
    const motor_feedback joint = {.q = e->joint_q[m], .qd = e->joint_qd[m], .tau = e->joint_tau[m]};
    motor_feedback motor;
    joint_to_motor(jm, &joint, &motor);
    mitf_reply r;
    MITF_ReplyFromFeedback(&jm->motor.mit, (uint8_t)jm->motor.node_id, &motor, &r);
    r.extended = jm->motor.reply_bytes == 8;
    MITF_PackReply(jm->motor.master_id, &r, reply);
    return 1;
  }
  mitf_reply r = {.motor = (uint8_t)jm->motor.node_id,
                  .p = kind ? c.p : 0x8000u,
                  .v = 0x7FFu,
                  .t = kind ? c.t : 0x7FFu,
                  .extended = jm->motor.reply_bytes == 8};
  MITF_PackReply(jm->motor.master_id, &r, reply);
  return 1;
}

/* A RobStride drive's answer to a frame to it (id its 29 bits): the
 * feedback every command gets (the manual: one type 2 frame each), its
 * mode running once enabled and reset once stopped, the fault an
 * injection set until a stop that clears faults (d[0] = 1); the position
 * and torque the command's, or the measured ones. */
static int robstride_answer(demu *e, int m, uint32_t id, const hf_can_frame *in, hf_can_frame *reply,
                            int room)
{
  const jm_motor *jm = &e->map->motors[m];
  const unsigned type = id >> 24 & 0x1Fu;
  if ((id & 0xFFu) != jm->motor.node_id || in->len != 8 || type == RSF_FEEDBACK)
    return 0;
  rsf_motion c = {0x8000u, 0x8000u, 0, 0, 0x8000u};
  uint8_t to;
  if (type == RSF_MOTION && RSF_UnpackMotion(in, &to, &c) == 0) {
    if (e->fault_pending[m]) {   /* the drive stops on its fault, and says so */
      e->rs_faults[m] = RSF_FAULT_OVERTEMPERATURE;
      e->mit_on[m] = 0;
      e->fault_pending[m] = 0;
    }
    RSF_MotionToSetpoint(&jm->motor.mit, &c, &e->command[m]);
    e->commanded[m] = 1;
  } else if (type == RSF_ENABLE) {
    e->mit_on[m] = e->rs_faults[m] == 0;   /* a drive in fault stays in reset */
  } else if (type == RSF_STOP) {
    e->mit_on[m] = 0;
    if (in->data[0] == 1)
      e->rs_faults[m] = 0;
  } else if (type != RSF_SET_ZERO && type != RSF_WRITE_PARAM) {
    return 0;
  }
  if (e->muted[m] || room < 1)
    return 0;
  rsf_feedback fb = {.type = RSF_FEEDBACK, .motor = (uint8_t)jm->motor.node_id,
                     .host = (uint8_t)jm->motor.host_id,
                     .mode = e->mit_on[m] ? RSF_MODE_RUNNING : RSF_MODE_RESET,
                     .faults = e->rs_faults[m], .p = c.p, .v = 0x8000u, .t = c.t, .temperature = 300};
  if (e->physical) {
    const motor_feedback joint = {.q = e->joint_q[m], .qd = e->joint_qd[m], .tau = e->joint_tau[m]};
    motor_feedback motor;
    joint_to_motor(jm, &joint, &motor);
    RSF_FeedbackFromSi(&jm->motor.mit, &motor, &fb);
    fb.faults = e->rs_faults[m];
  }
  RSF_PackFeedback(&fb, reply);
  return 1;
}

/* A Damiao drive's register `rid` as the emulation keeps it. */
static uint32_t damiao_register(const demu *e, int m, unsigned rid)
{
  switch (rid) {
  case DMF_RID_TIMEOUT: return e->dm_timeout[m];
  case DMF_RID_CTRL_MODE: return e->dm_ctrl_mode[m];
  case DMF_RID_PMAX: case DMF_RID_VMAX: case DMF_RID_TMAX:
    return DMF_FloatBits(e->dm_range[m][rid - DMF_RID_PMAX]);
  default: return 0;
  }
}

/* A register request to Damiao drive m (on 0x7FF, its CAN id in d[0..1]):
 * a write of the CAN timeout or control mode kept, every read and write
 * answered on its master id with the register's value. */
static int damiao_register_answer(demu *e, int m, const hf_can_frame *in, hf_can_frame *reply, int room)
{
  const jm_motor *jm = &e->map->motors[m];
  dmf_register r;
  if (DMF_UnpackRegister(in, &r) != 0 || r.can_id != jm->motor.node_id)
    return 0;
  if (r.op == DMF_OP_WRITE && r.rid == DMF_RID_TIMEOUT)
    e->dm_timeout[m] = r.value;
  else if (r.op == DMF_OP_WRITE && r.rid == DMF_RID_CTRL_MODE)
    e->dm_ctrl_mode[m] = r.value;
  if (e->muted[m] || room < 1)
    return 0;
  r.value = damiao_register(e, m, r.rid);
  DMF_PackRegister(jm->motor.master_id, &r, reply);
  return 1;
}

/* A Damiao drive's answer to a frame to it: a feedback (on its master id)
 * to every command and special, enabled after FC (unless in fault),
 * disabled after FD; an injected fault (over-temperature) at the next
 * command, until FB clears it; register requests answered. */
static int damiao_answer(demu *e, int m, uint32_t id, const hf_can_frame *in, hf_can_frame *reply, int room)
{
  const jm_motor *jm = &e->map->motors[m];
  if (id == DMF_REGISTER_ID)
    return damiao_register_answer(e, m, in, reply, room);
  if (id != jm->motor.node_id || in->len != 8)
    return 0;
  mitf_command c = {0x8000u, 0x7FFu, 0, 0, 0x7FFu};
  unsigned special = DMF_Special(in);
  if (special) {
    if (special == DMF_ENABLE)
      e->mit_on[m] = e->dm_fault[m] == 0;   /* a drive in fault stays disabled */
    else if (special == DMF_DISABLE)
      e->mit_on[m] = 0;
    else if (special == DMF_CLEAR_ERROR)
      e->dm_fault[m] = 0;
  } else {
    MITF_UnpackCommand(in, &c, &special);
    if (e->fault_pending[m]) {   /* the drive stops on its fault, and says so */
      e->dm_fault[m] = DMF_STATE_MOS_OVERTEMP;
      e->mit_on[m] = 0;
      e->fault_pending[m] = 0;
    }
    MITF_CommandToSetpoint(&jm->motor.mit, &c, &e->command[m]);
    e->commanded[m] = 1;
  }
  if (e->muted[m] || room < 1)
    return 0;
  const unsigned state = e->dm_fault[m] ? e->dm_fault[m] : e->mit_on[m] ? DMF_STATE_ENABLED : DMF_STATE_DISABLED;
  dmf_feedback fb = {.state = state, .motor = jm->motor.node_id & 0xFu, .p = c.p, .v = 0x7FFu, .t = c.t,
                     .mos_temperature = 30, .rotor_temperature = 30};
  if (e->physical) {
    const motor_feedback joint = {.q = e->joint_q[m], .qd = e->joint_qd[m], .tau = e->joint_tau[m]};
    motor_feedback motor;
    joint_to_motor(jm, &joint, &motor);
    motor.has_temperature = 1;
    motor.temperature = 30.0;
    DMF_FeedbackFromSi(&jm->motor.mit, state, jm->motor.node_id, &motor, &fb);
  }
  DMF_PackFeedback(jm->motor.master_id, &fb, reply);
  return 1;
}

/* The statusword after controlword cw (docs/design.md section 5). */
static uint16_t next_statusword(uint16_t sw, uint16_t prev_cw, uint16_t cw)
{
  if ((sw & 0x4F) == CIA_SW_FAULT)   /* fault: only a rising edge on bit 7 leaves it */
    return (cw & CIA_CW_FAULT_RESET) && !(prev_cw & CIA_CW_FAULT_RESET) ? CIA_SW_SWITCH_ON_DISABLED : sw;
  if (!(cw & 0x02))
    return CIA_SW_SWITCH_ON_DISABLED;   /* disable voltage */
  if ((cw & 0x87) == CIA_CW_SHUTDOWN)
    return CIA_SW_READY_TO_SWITCH_ON;
  const int on = sw == CIA_SW_READY_TO_SWITCH_ON || sw == CIA_SW_SWITCHED_ON ||
                 sw == CIA_SW_OPERATION_ENABLED;
  if ((cw & 0x8F) == CIA_CW_SWITCH_ON)
    return on ? CIA_SW_SWITCHED_ON : sw;
  if ((cw & 0x8F) == CIA_CW_ENABLE_OPERATION)
    return sw == CIA_SW_SWITCHED_ON || sw == CIA_SW_OPERATION_ENABLED ? CIA_SW_OPERATION_ENABLED
           : sw == CIA_SW_READY_TO_SWITCH_ON ? CIA_SW_SWITCHED_ON : sw;
  return sw;
}

static void cia_nmt(demu_cia_drive *dv, uint8_t command)
{
  if (command == CIA_NMT_START)
    dv->nmt = CIA_STATE_OPERATIONAL;
  else if (command == CIA_NMT_PRE_OPERATIONAL)
    dv->nmt = CIA_STATE_PRE_OPERATIONAL;
  else if (command == CIA_NMT_STOP)
    dv->nmt = CIA_STATE_STOPPED;
  else if (command == CIA_NMT_RESET_NODE || command == CIA_NMT_RESET_COMMUNICATION)
    *dv = POWER_ON;
}

/* The emulated drive's object dictionary, as far as a master writes it
 * (CiA 301 communication objects, CiA 402's modes of operation): index,
 * the sub-indices that may be written and their size in bytes. A PDO's
 * communication parameter's sub-index 0 (the highest sub-index) is read
 * only; a mapping's sub-index 0 is its entry count. */
typedef struct {
  uint16_t index;
  uint8_t first_sub, last_sub, size;
} demu_od_entry;

static const demu_od_entry OD[] = {
  {0x6060, 0, 0, 1},   /* modes of operation */
  {0x1017, 0, 0, 2},   /* producer heartbeat time, ms */
  {0x1400, 1, 1, 4}, {0x1400, 2, 2, 1},   /* RPDO1: COB-ID, transmission type */
  {0x1800, 1, 1, 4}, {0x1800, 2, 2, 1},   /* TPDO1 */
  {0x1801, 1, 1, 4}, {0x1801, 2, 2, 1},   /* TPDO2 */
  {0x1600, 0, 0, 1}, {0x1600, 1, 8, 4},   /* RPDO1 mapping: count, entries */
  {0x1A00, 0, 0, 1}, {0x1A00, 1, 8, 4},   /* TPDO1 mapping */
  {0x1A01, 0, 0, 1}, {0x1A01, 1, 8, 4},   /* TPDO2 mapping */
};

/* The SDO abort code (CiA 301) a real drive gives an expedited download
 * of `size` bytes to index:sub, or 0 if it takes it. */
static uint32_t od_abort_code(uint16_t index, uint8_t sub, int size)
{
  int known_index = 0;
  for (size_t k = 0; k < sizeof OD / sizeof OD[0]; k++) {
    if (OD[k].index != index)
      continue;
    known_index = 1;
    if (sub >= OD[k].first_sub && sub <= OD[k].last_sub)
      return size == OD[k].size ? 0u : 0x06070010u;   /* data type length does not match */
  }
  if (!known_index)
    return 0x06020000u;   /* object does not exist */
  if (sub == 0 && (index == 0x1400 || index == 0x1800 || index == 0x1801))
    return 0x06010002u;   /* attempt to write a read-only object */
  return 0x06090011u;     /* sub-index does not exist */
}

/* An expedited download's size from its command byte, or -1 (not one). */
static int sdo_download_size(uint8_t command)
{
  return command == CIA_SDO_DOWNLOAD_1 ? 1 : command == CIA_SDO_DOWNLOAD_2 ? 2
       : command == CIA_SDO_DOWNLOAD_4 ? 4 : -1;
}

/* CiA 402 drive m's answers to `in` (id its standard 11 bits). */
static int cia_answer(demu *e, int m, uint32_t id, const hf_can_frame *in, hf_can_frame *out,
                      int room)
{
  const jm_motor *jm = &e->map->motors[m];
  demu_cia_drive *dv = &e->cia[m];
  const uint32_t node = jm->motor.node_id;
  const uint8_t *d = in->data;
  const int live = !e->muted[m];
  if (id == CIA_COB_RPDO1 + node)
    e->commanded[m] = 1;   /* the lockstep clock counts every cycle's RPDO1 */
  if (id == CIA_COB_NMT && in->len >= 2 && (d[1] == 0 || d[1] == node)) {
    cia_nmt(dv, d[0]);
  } else if (id == CIA_COB_SDO_RX + node && in->len == 8 && live && room >= 1) {
    const int size = sdo_download_size(d[0]);
    const uint32_t abort_code = size < 0 ? 0x05040001u   /* command specifier not valid */
                                         : od_abort_code(CIA_GetU16(&d[1]), d[3], size);
    if (abort_code) {
      CIA_PackSdoAnswer(node, in, CIA_SDO_ABORT, abort_code, out);
      return 1;
    }
    if (CIA_GetU16(&d[1]) == CIA_OBJ_MODES_OF_OPERATION)   /* keep 0x6060 */
      dv->mode = d[4];
    CIA_PackSdoAnswer(node, in, CIA_SDO_DOWNLOAD_OK, 0, out);
    return 1;
  } else if (id == CIA_COB_RPDO1 + node && in->len >= 4 && dv->nmt == CIA_STATE_OPERATIONAL) {
    if (e->fault_pending[m]) {
      dv->statusword = CIA_SW_FAULT;   /* once: a fault reset then clears it */
      e->fault_pending[m] = 0;
    }
    uint16_t cw;
    int16_t torque;
    CIA_UnpackRpdo1(in, &cw, &torque);
    dv->statusword = next_statusword(dv->statusword, dv->controlword, cw);
    dv->controlword = cw;
    dv->torque = torque;
  } else if (id == CIA_COB_SYNC && dv->nmt == CIA_STATE_OPERATIONAL && live && room >= 2) {
    const double cpr = jm->motor.counts_per_rad > 0 ? jm->motor.counts_per_rad : 1.0;
    const motor_feedback joint = {.q = e->joint_q[m], .qd = e->joint_qd[m], .tau = e->joint_tau[m]};
    motor_feedback motor;
    joint_to_motor(jm, &joint, &motor);
    CIA_PackTpdo1(node, dv->statusword, (int32_t)lround(motor.q * cpr), &out[0]);
    if (e->physical)
      CIA_PackTpdo2(node, (int32_t)lround(motor.qd * cpr),
                    (int16_t)lround(motor.tau / jm->motor.rated_torque * 1000.0), &out[1]);
    else
      CIA_PackTpdo2(node, 0, dv->torque, &out[1]);
    return 2;
  }
  return 0;
}

/* One emulated protocol, found by the driver's method table (each
 * protocol's drive side is written here once; the host side is the
 * driver's). */
typedef struct {
  const motor_driver *driver;   /* the host side it answers */
  int one_per_id;           /* a frame is one motor's alone (stop at the first match) */
  int faults;               /* DEMU_InjectFault applies */
  int answers_per_cycle;    /* the most frames a drive sends a cycle (MIT: its reply; CiA 402:
                             * TPDO1 and TPDO2 at each SYNC) */
  /* motor m's answers to frame `in` (id its 11 or 29 bits, as the driver's) */
  int (*answer)(demu *e, int m, uint32_t id, const hf_can_frame *in, hf_can_frame *out, int room);
} demu_protocol;

static const demu_protocol PROTOCOLS[] = {
    {.driver = &MOT_DRIVER_MIT, .one_per_id = 1, .faults = 0, .answers_per_cycle = 1, .answer = mit_answer},
    {.driver = &MOT_DRIVER_CIA402, .one_per_id = 0, .faults = 1, .answers_per_cycle = 2, .answer = cia_answer},
    {.driver = &MOT_DRIVER_ROBSTRIDE, .one_per_id = 0, .faults = 1, .answers_per_cycle = 1,
     .answer = robstride_answer},
    {.driver = &MOT_DRIVER_DAMIAO, .one_per_id = 0, .faults = 1, .answers_per_cycle = 1,
     .answer = damiao_answer},
};

static const demu_protocol *protocol_of(const jm_motor *jm)
{
  for (size_t i = 0; i < sizeof PROTOCOLS / sizeof PROTOCOLS[0]; i++)
    if (jm->driver == PROTOCOLS[i].driver)
      return &PROTOCOLS[i];
  return NULL;
}

int DEMU_Init(demu *e, const jm_map *map)
{
  memset(e, 0, sizeof *e);
  e->map = map;
  for (int m = 0; m < JM_MOTORS; m++) {
    e->cia[m] = POWER_ON;
    if (!protocol_of(&map->motors[m]))
      return -1;
    /* a Damiao drive's range registers hold its model's (DMF_RangeRegisters) */
    DMF_RangeRegisters(&map->motors[m].motor.mit, &e->dm_range[m][0], &e->dm_range[m][1], &e->dm_range[m][2]);
  }
  return 0;
}

int DEMU_InjectFault(demu *e, int m)
{
  if (!protocol_of(&e->map->motors[m])->faults)
    return -1;
  e->fault_pending[m] = 1;
  return 0;
}

int DEMU_Receive(demu *e, int bus, const hf_can_frame *in, hf_can_frame *out, int max)
{
  if (in->id & (CANF_RTR | CANF_ERR))
    return 0;
  const int extended = (in->id & CANF_EFF) != 0;
  const uint32_t id = in->id & (extended ? CANF_EFF_MASK : CANF_SFF_MASK);
  int n = 0;
  for (int m = 0; m < JM_MOTORS; m++) {
    const jm_motor *jm = &e->map->motors[m];
    if (jm->bus != bus || jm->driver->extended_ids != extended)
      continue;   /* 11- and 29-bit identifiers are different frames */
    const demu_protocol *p = protocol_of(jm);
    const int got = p->answer(e, m, id, in, &out[n], max - n);
    n += got;
    if (p->one_per_id && (got > 0 || (jm->motor.node_id == id && in->len == 8)))
      break;
  }
  return n;
}

int DEMU_MaxAnswers(const demu *e, int bus)
{
  int n = 0;
  for (int m = 0; m < JM_MOTORS; m++)
    if (e->map->motors[m].bus == bus)
      n += protocol_of(&e->map->motors[m])->answers_per_cycle;
  return n;
}

int DEMU_Heartbeats(const demu *e, int bus, hf_can_frame *out, int max)
{
  int n = 0;
  for (int m = 0; m < JM_MOTORS && n < max; m++) {
    const jm_motor *jm = &e->map->motors[m];
    if (jm->bus != bus || !jm->driver->heartbeats || e->muted[m])
      continue;
    CIA_PackHeartbeat(jm->motor.node_id, e->cia[m].nmt, &out[n++]);
  }
  return n;
}

void DEMU_SetMeasured(demu *e, int m, double q, double qd, double tau)
{
  e->physical = 1;
  e->joint_q[m] = q;
  e->joint_qd[m] = qd;
  e->joint_tau[m] = tau;
}

static double clamp(double x, double lo, double hi)
{
  return x < lo ? lo : x > hi ? hi : x;
}

int DEMU_Applying(const demu *e, int m)
{
  return e->map->motors[m].driver->operating ? e->cia[m].statusword == CIA_SW_OPERATION_ENABLED
                                             : e->mit_on[m];
}

int DEMU_AllApplying(const demu *e)
{
  for (int m = 0; m < JM_MOTORS; m++)
    if (!DEMU_Applying(e, m))
      return 0;
  return 1;
}

double DEMU_JointTorque(const demu *e, int m, double q, double qd)
{
  const jm_motor *jm = &e->map->motors[m];
  const motor_feedback joint = {.q = q, .qd = qd};
  motor_feedback motor;
  joint_to_motor(jm, &joint, &motor);
  double t = 0.0;
  if (DEMU_Applying(e, m) && jm->driver->operating) {   /* CiA 402: the target torque */
    t = e->cia[m].torque / 1000.0 * jm->motor.rated_torque;
  } else if (DEMU_Applying(e, m)) {
    const motor_setpoint *c = &e->command[m];
    const mit_ranges *r = &jm->motor.mit;
    t = clamp(c->kp * (c->q - motor.q) + c->kd * (c->qd - motor.qd) + c->tau, r->t_min, r->t_max);
  }
  return jm->direction * t * jm->gear_ratio;
}

int DEMU_AllCommanded(const demu *e)
{
  for (int m = 0; m < JM_MOTORS; m++)
    if (!e->commanded[m])
      return 0;
  return 1;
}

void DEMU_ClearCommanded(demu *e)
{
  memset(e->commanded, 0, sizeof e->commanded);
}
