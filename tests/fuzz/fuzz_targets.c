/*
 * fuzz_targets.c: the libFuzzer entry points, one per parser of untrusted
 * input, selected at build time with -DFUZZ_TARGET=n:
 *
 *   1 problem_json  a hexforce-solve line (jansson), then a solve
 *   2 config        the YAML robot model, joint map and daemon section
 *   3 candump       a candump log line
 *   4 feedback      a CAN frame into the MIT and CiA 402 decoders
 *   5 body_state    an LCM packet on HEXFORCE_BODY_STATE or HEXFORCE_COMMAND,
 *                   then a controller tick
 *
 * Built with clang -fsanitize=fuzzer,address,undefined for a campaign
 * (tests/fuzz/run-campaign), and with fuzz_replay.c (a main that feeds every
 * file of a corpus directory) for the regression run CTest does with gcc.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "config/robot_config.h"
#include "control/fdist.h"
#include "daemon/core/controller.h"
#include "daemon/io/lcm_marshal.h"
#include "drivers/candump.h"
#include "drivers/motor.h"
#include "tools/problem_json.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#ifndef FUZZ_TARGET
#error "define FUZZ_TARGET (1..5)"
#endif

#if FUZZ_TARGET == 1
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  static fd_solver *solver;
  static hf_robot base;
  if (!solver) {
    solver = FD_Create();
    ROB_SetPaperDefaults(&base);
  }
  pj_request req;
  char err[256];
  if (PJ_Parse((const char *)data, size, &base, &req, err, sizeof err) == 0) {
    fd_result res;
    FD_Solve(solver, &req.robot, &req.problem, req.method, &res);
    char out[8192];
    PJ_FormatResult(&res, NULL, 0, out, sizeof out);
  }
  return 0;
}
#elif FUZZ_TARGET == 2
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  hf_robot robot;
  jm_map map;
  hf_daemon_settings set;
  char err[512];
  RCFG_LoadString((const char *)data, size, "fuzz.yaml", &robot, err, sizeof err);
  RCFG_LoadJointMapString((const char *)data, size, "fuzz.yaml", &map, err, sizeof err);
  RCFG_LoadDaemonString((const char *)data, size, "fuzz.yaml", &set, err, sizeof err);
  return 0;
}
#elif FUZZ_TARGET == 3
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  char line[512];
  const size_t n = size < sizeof line - 1 ? size : sizeof line - 1;
  memcpy(line, data, n);
  line[n] = '\0';
  cdl_record rec;
  char err[128];
  if (CDL_Parse(line, &rec, err, sizeof err) == 0) {
    char out[128];
    CDL_Format(&rec, 9, out, sizeof out);
  }
  return 0;
}
#elif FUZZ_TARGET == 4
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  if (size < 5)
    return 0;
  hf_can_frame f;
  memset(&f, 0, sizeof f);
  memcpy(&f.id, data, 4);
  f.len = data[4];   /* not clamped: the decoders must refuse a bad length */
  if (f.len > 8)
    f.len = (uint8_t)(f.len % 9);
  memcpy(f.data, data + 5, size - 5 < 8 ? size - 5 : 8);
  motor_config mit = {.node_id = 1, .mit = MOT_AK80_9};
  motor_config cia = {.node_id = 1, .mit = MOT_AK80_9, .rated_torque = 2.5, .counts_per_rad = 651.9};
  motor_state st;
  motor_feedback fb;
  MOT_InitState(&st);
  MOT_DRIVER_MIT.decode(&mit, &st, &f, 1.0, &fb);
  MOT_InitState(&st);
  MOT_DRIVER_CIA402.decode(&cia, &st, &f, 1.0, &fb);
  motor_config rs = {.node_id = 1, .host_id = 0xFD, .mit = MOT_ROBSTRIDE_MODELS[3]};
  MOT_InitState(&st);
  MOT_DRIVER_ROBSTRIDE.decode(&rs, &st, &f, 1.0, &fb);
  /* Damiao, with a register answer due (the bring-up's first step sent):
   * a frame is an answer, a feedback or refused */
  motor_config dm = {.node_id = 1, .master_id = 0x11, .drive_timeout = 0.1, .mit = MOT_DAMIAO_MODELS[4]};
  MOT_InitState(&st);
  hf_can_frame out[4];
  MOT_DRIVER_DAMIAO.enable(&dm, &st, out, 4);
  MOT_DRIVER_DAMIAO.poll(&dm, &st, 0.0, out, 4);
  MOT_DRIVER_DAMIAO.decode(&dm, &st, &f, 1.0, &fb);
  return 0;
}
#elif FUZZ_TARGET == 5
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
  static controller *ctl;
  static cgt_gate *gate;
  static int ready;
  static ctl_output out;
  if (!ready) {
    hf_robot robot;
    jm_map map;
    hf_daemon_settings set;
    char err[256];
    if (RCFG_Load(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml", &robot, err, sizeof err) ||
        RCFG_LoadJointMap(HEXFORCE_SOURCE_DIR "/config/paper-hexapod-ak80.yaml", &map, err, sizeof err))
      abort();
    DSET_SetDefaults(&set);
    set.auto_enable = 1;
    set.auto_recover = 1;
    set.allow_unauthenticated = 1;
    if (!(ctl = CTL_Initialise(&robot, &map, &set, 1, err, sizeof err)) ||
        !(gate = CGT_Initialise(set.allow_unauthenticated)))
      abort();
    ready = 1;
  }
  static double now = 1.0;
  now += 0.002;
  /* the first byte picks the channel, the rest is the packet */
  cgt_command cmd;
  if (size > 0 && (data[0] & 1)) {
    if (LMS_Command(gate, data + 1, (int)size - 1, now, &cmd)) {
      CTL_Accept(ctl, &cmd);
      CGT_Taken(gate, cmd.seq);
    }
    char gate_line[512];
    while (CGT_NextLog(gate, gate_line, sizeof gate_line) >= 0) {
    }
  } else
    LMS_BodyState(ctl, size ? data + 1 : data, size ? (int)size - 1 : 0, now);
  CTL_Tick(ctl, now, NULL, &out);
  /* whatever came in: nothing non-finite and nothing beyond tau_max goes out */
  for (int m = 0; m < JM_MOTORS; m++) {
    const motor_setpoint sent = CTL_Sent(ctl, m);
    const motor_setpoint *s = &sent;
    if (!(s->q == s->q && s->tau == s->tau && s->kp == s->kp && s->kd == s->kd) ||
        s->tau > CTL_Robot(ctl)->leg[m / 3].tau_max[m % 3] || s->tau < -CTL_Robot(ctl)->leg[m / 3].tau_max[m % 3])
      abort();
  }
  char line[512];
  while (CTL_PopEvent(ctl, line, sizeof line) >= 0) {
  }
  return 0;
}
#else
#error "FUZZ_TARGET must be 1..5"
#endif
