/*
 * hexforce-replay: the paper's crawl through the real daemon, judged at the
 * bus.
 *
 *   play     publish the crawl's body states on LCM in real time (or write
 *            them as an LCM log, --write-log, for lcm-logplayer);
 *   emulate  answer as the joint map's drives would: MIT (a 6-byte reply to
 *            every setpoint, position following the command) and CiA 402
 *            (NMT, the 0x6060 SDO, the statusword state machine driven by
 *            the controlword, TPDO1/TPDO2 at every SYNC with the positions
 *            of the state sent last, heartbeats at 10 Hz), with faults on
 *            request (a motor that goes silent);
 *   record   the bus as a candump log (--record FILE), beside it the daemon's
 *            account of each tick (FILE.answers: the state it answered, the
 *            torques and gains it sent; sim_replay/replay/answer_file.h), and
 *            every LCM message as an LCM log (--record-lcm FILE);
 *   verify   decode every setpoint frame of a candump log, recover the
 *            joint torques and the foot forces (f = -J^-T tau at the
 *            commanded angles) and check them against the scenario.
 *
 * Exit status: 0 when every check passed (or nothing was verified), 1 when
 * a check failed, 2 on a usage, configuration or I/O error.
 */
#define _GNU_SOURCE   /* ppoll */
#include <errno.h>
#include <lcm/eventlog.h>
#include <lcm/lcm.h>
#include <math.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cli/cli.h"
#include "cli/clock.h"
#include "config/robot_config.h"
#include "control/kinematics.h"
#include "drivers/can_transport.h"
#include "drivers/candump.h"
#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"
#include "hexforce_status_t.h"
#include "sim_replay/replay/answer_listener.h"
#include "sim_replay/world/drive_buses.h"
#include "sim_replay/world/drive_side.h"
#include "sim_replay/world/drive_emu.h"
#include "sim_replay/world/paper_crawl.h"
#include "sim_replay/replay/play_record.h"
#include "sim_replay/replay/answer_file.h"
#include "sim_replay/replay/replay_verify.h"
#include "sim_replay/replay/crawl_scenario.h"
#include "daemon/io/command_auth.h"

typedef struct {
  const char *config, *scenario_path, *lcm_url, *record, *record_lcm, *write_log, *verify_file;
  const char *forces_csv, *trajectory_csv, *command_key, *answers;
  double rate, cycles, pause_at, pause_for, estop_at, mute_at, settle, warmup, fault_at;
  double clear_fault_at, recover_s, delta_glitch_at;
  int emulate, enable, verify, mute_motor, fault_motor;
  double max_gap;
  double max_incomplete;
} options;

/* The longest the crawl waits for RUNNING after --enable, s. */
#define HOLD_MAX_S 20.0

static void usage(FILE *f)
{
  fprintf(f,
    "usage: hexforce-replay --config ROBOT.yaml [--scenario FILE] [--rate HZ] [--cycles N]\n"
    "         [--lcm-url URL] [--enable] [--emulate] [--record FILE] [--record-lcm FILE]\n"
    "         [--verify] [--forces-csv FILE] [--trajectory-csv FILE]\n"
    "         [--pause-at T:DUR] [--estop-at T] [--clear-fault-at T] [--mute-at L.J:T]\n"
    "         [--settle S]\n"
    "       hexforce-replay --config ROBOT.yaml [--scenario FILE] --write-log FILE [--rate HZ] [--cycles N]\n"
    "       hexforce-replay --config ROBOT.yaml [--scenario FILE] --verify-log CANDUMP [--rate HZ]\n"
    "  --scenario FILE   crawl parameters (default: the paper's, sim_replay/scenarios/paper-crawl.yaml)\n"
    "  --rate HZ         body states per second (500), and the daemon's expected loop rate\n"
    "  --cycles N        gait cycles to play (1; a cycle is 22 tp = 4.4 s)\n"
    "  --enable          send an ENABLE command after the first states (else the daemon\n"
    "                    needs auto_enable)\n"
    "  --command-key F   sign it with this key (the daemon's daemon.command_key)\n"
    "  --emulate         answer the motors on the joint map's interfaces (vcan)\n"
    "  --record FILE     the bus (every frame the emulator sees) as a candump log\n"
    "  --record-lcm FILE every LCM message during the play as an LCM log\n"
    "  --verify          verify the recorded bus at the end (needs --record)\n"
    "  --verify-log F    verify an existing candump log, play nothing\n"
    "  --answers F       with --verify-log: the daemon's answers recorded with it\n"
    "                    (FILE.answers of --record); CiA 402 ticks need them\n"
    "  --forces-csv F    per tick: the forces recovered from the bus (verify)\n"
    "  --trajectory-csv F  per body state: t, x, y, z, heading, phase (play, write-log)\n"
    "  --pause-at T:DUR  stop publishing at T s for DUR s (stale input): DUR of the\n"
    "                    player's waking time, a stall of its own not counted\n"
    "  --estop-at T      send an ESTOP command at T s, and again every 0.1 s until the\n"
    "                    daemon reports ESTOP (at most 10 times)\n"
    "  --clear-fault-at T  send a CLEAR_FAULT command (signed with --command-key) at T s,\n"
    "                    and again every 0.1 s until T + 0.9 s (a datagram can be lost)\n"
    "  --mute-at L.J:T   leg L's joint J (1..6, 1..3) stops answering at T s (CiA 402:\n"
    "                    no PDOs, no heartbeat)\n"
    "  --fault-at L.J:T  CiA 402 joint L.J drops to fault (statusword 0x0008) at T s,\n"
    "                    until a fault reset\n"
    "  --settle S        keep emulating and recording S s after the last state (0.3)\n"
    "  --warmup S        first S s standing at the crawl's start pose (0): the robot\n"
    "                    stands before it walks\n"
    "  --max-gap-ms MS   verify: largest gap between two setpoints of a motor (50,\n"
    "                    the daemon's default input timeout)\n"
    "  --max-incomplete-percent P  verify: up to P %% of the ticks may miss a motor's\n"
    "                    setpoint, each noted and not judged (0: any fails the run)\n"
    "  --delta-glitch-at T  write-log: the state at crawl time T with its delta halved,\n"
    "                    a planner's glitch (a negative control for verify's continuity)\n"
    "  --recover-s S     verify: after an injected fault clears (input back, fault\n"
    "                    reset), the daemon may take S s to be RUNNING again (0.5)\n"
    "  --version, --help\n"
    "\n"
    "With --enable the crawl waits, standing at its start pose, until the daemon\n"
    "reports RUNNING (the ENABLE is repeated every 0.5 s) and, with --emulate, every\n"
    "drive applies torque (MIT in motor mode, CiA 402 operation enabled), for at\n"
    "most %g s, as an operator does: the schedule's times count from there.\n"
    "\n"
    "A player that wakes late skips the states due meanwhile. Where that departs\n"
    "from the scenario (a phase of the gait skipped whole; a pause too late for\n"
    "the daemon's return to be seen), a line beginning 'hexforce-replay: not\n"
    "played as declared:' says so; the verdict judges what was played.\n", HOLD_MAX_S);
}

/* "LEG.JOINT:T" (legs 1..6, joints 1..3, as the configuration counts them)
 * into the motor index and the time. Returns 0 or -1. */
static int joint_at(const char *v, int *motor, double *t)
{
  int leg, joint;
  char end;
  if (sscanf(v, "%d.%d:%lf%c", &leg, &joint, t, &end) != 3 || leg < 1 || leg > 6 || joint < 1 ||
      joint > 3 || !(*t >= 0))
    return -1;
  *motor = 3 * (leg - 1) + (joint - 1);
  return 0;
}

static int parse_pause(void *opts, const char *v)
{
  options *o = opts;
  char end;
  return sscanf(v, "%lf:%lf%c", &o->pause_at, &o->pause_for, &end) == 2 && o->pause_at >= 0 &&
                 o->pause_for > 0
             ? 0 : -1;
}

static int parse_mute(void *opts, const char *v)
{
  options *o = opts;
  return joint_at(v, &o->mute_motor, &o->mute_at);
}

static int parse_fault(void *opts, const char *v)
{
  options *o = opts;
  return joint_at(v, &o->fault_motor, &o->fault_at);
}

#define STR(n, f) {.name = n, .kind = CLI_STRING, .offset = offsetof(options, f)}
#define FLAG(n, f) {.name = n, .kind = CLI_FLAG, .offset = offsetof(options, f)}
#define TIME(n, f) {.name = n, .kind = CLI_DOUBLE, .offset = offsetof(options, f), .min = 0, .max = 1e6, \
                    .expect = "seconds, 0 or more"}
static const cli_option OPTIONS[] = {
    STR("config", config), STR("scenario", scenario_path), STR("lcm-url", lcm_url), STR("record", record),
    STR("record-lcm", record_lcm), STR("write-log", write_log), STR("verify-log", verify_file),
    STR("forces-csv", forces_csv), STR("answers", answers), STR("command-key", command_key),
    STR("trajectory-csv", trajectory_csv),
    {.name = "rate", .kind = CLI_DOUBLE, .offset = offsetof(options, rate), .min = 10, .max = 2000,
     .expect = "10..2000 Hz"},
    {.name = "cycles", .kind = CLI_DOUBLE, .offset = offsetof(options, cycles), .min = 0, .max = 1000,
     .flags = CLI_MIN_OPEN, .expect = "gait cycles, over 0 to 1000"},
    TIME("settle", settle), TIME("warmup", warmup), TIME("estop-at", estop_at),
    TIME("clear-fault-at", clear_fault_at), TIME("recover-s", recover_s),
    TIME("delta-glitch-at", delta_glitch_at),
    {.name = "max-gap-ms", .kind = CLI_DOUBLE, .offset = offsetof(options, max_gap), .min = 0, .max = 60000,
     .flags = CLI_MIN_OPEN, .scale = 1e-3, .expect = "ms, above 0"},
    {.name = "max-incomplete-percent", .kind = CLI_DOUBLE, .offset = offsetof(options, max_incomplete),
     .min = 0, .max = 10, .scale = 1e-2, .expect = "0 to 10"},
    {.name = "pause-at", .kind = CLI_CUSTOM, .parse = parse_pause, .expect = "T:DUR (seconds, DUR > 0)"},
    {.name = "mute-at", .kind = CLI_CUSTOM, .parse = parse_mute, .expect = "LEG.JOINT:T (1..6.1..3:seconds)"},
    {.name = "fault-at", .kind = CLI_CUSTOM, .parse = parse_fault, .expect = "LEG.JOINT:T (1..6.1..3:seconds)"},
    FLAG("emulate", emulate), FLAG("enable", enable), FLAG("verify", verify),
};
#undef STR
#undef FLAG
#undef TIME
static const cli_spec SPEC = CLI_SPEC("hexforce-replay", usage, OPTIONS);

/* Parses argv into *o. Returns -1 to go on, else the exit status (0 after
 * --help or --version, 2 on a usage error, said). */
static int parse(int argc, char **argv, options *o)
{
  memset(o, 0, sizeof *o);
  o->lcm_url = "udpm://239.255.76.67:7667?ttl=0";
  o->rate = 500;
  o->cycles = 1;
  o->pause_at = o->estop_at = o->mute_at = o->clear_fault_at = -1;
  o->mute_motor = -1;
  o->fault_motor = -1;
  o->fault_at = -1;
  o->settle = 0.3;
  o->max_gap = 0.050;
  o->recover_s = 0.5;
  o->delta_glitch_at = -1;
  const int first = CLI_Parse(&SPEC, argc, argv, o);
  if (first <= 0) return first == 0 ? 0 : 2;
  if (first < argc) return CLI_Fail(&SPEC, "unexpected argument '%s'", argv[first]);
  if (!o->config) return CLI_Fail(&SPEC, "--config ROBOT.yaml is needed");
  if (o->verify && !o->record) return CLI_Fail(&SPEC, "--verify checks the recording: give --record FILE");
  return -1;
}

/* The body state of the crawl at t. */
static void crawl_message(const pc_scenario *sc, const hf_robot *rb, double t, int64_t seq,
                          hexforce_body_state_t *m, pc_state *st)
{
  PC_State(sc, rb, t, st);
  memset(m, 0, sizeof *m);
  m->utime = (int64_t)(t * 1e6);
  m->seq = seq;
  memcpy(m->position, st->body, sizeof m->position);
  m->orientation[0] = cos(st->heading / 2);
  m->orientation[3] = sin(st->heading / 2);
  for (int j = 0; j < HF_LEGS; j++) {
    memcpy(m->feet[j], st->feet_world[j], sizeof m->feet[j]);
    m->mode[j] = (int8_t)st->problem.mode[j];
  }
  m->delta = st->problem.delta;
  memcpy(m->load, st->problem.load, sizeof m->load);
}

/* --trajectory-csv: its header, and one body state's row. */
static void trajectory_header(FILE *f)
{
  fprintf(f, "t,x,y,z,heading,phase,delta\n");
}

static void trajectory_row(FILE *f, double t, const pc_state *st)
{
  fprintf(f, "%.6f,%.6f,%.6f,%.6f,%.6f,%s,%.6f\n", t, st->body[0], st->body[1], st->body[2], st->heading,
          PC_PhaseName(st->phase), st->delta);
}

static int write_log(const options *o, const pc_scenario *sc, const hf_robot *rb)
{
  lcm_eventlog_t *log = lcm_eventlog_create(o->write_log, "w");
  if (!log) {
    fprintf(stderr, "hexforce-replay: %s: cannot create the LCM log\n", o->write_log);
    return 2;
  }
  FILE *traj = NULL;
  if (o->trajectory_csv) {
    traj = fopen(o->trajectory_csv, "w");
    if (!traj) {
      fprintf(stderr, "hexforce-replay: %s: %s\n", o->trajectory_csv, strerror(errno));
      lcm_eventlog_destroy(log);
      return 2;
    }
    trajectory_header(traj);
  }
  const long n = lround(o->cycles * PC_Period(sc) * o->rate);
  uint8_t buf[2048];
  for (long k = 0; k < n; k++) {
    hexforce_body_state_t m;
    pc_state st;
    crawl_message(sc, rb, k / o->rate, k + 1, &m, &st);
    if (o->delta_glitch_at >= 0 && lround(o->delta_glitch_at * o->rate) == k)
      m.delta *= 0.5;   /* the injected planner defect */
    const int len = hexforce_body_state_t_encode(buf, 0, sizeof buf, &m);
    lcm_eventlog_event_t ev = {k, 1000000000000LL + (int64_t)(k * 1e6 / o->rate), 19, len,
                               (char *)"HEXFORCE_BODY_STATE", buf};
    if (len < 0 || lcm_eventlog_write_event(log, &ev) != 0) {
      fprintf(stderr, "hexforce-replay: %s: write failed\n", o->write_log);
      lcm_eventlog_destroy(log);
      if (traj)
        fclose(traj);
      return 2;
    }
    if (traj)
      trajectory_row(traj, k / o->rate, &st);
  }
  lcm_eventlog_destroy(log);
  if (traj && fclose(traj) != 0) {
    fprintf(stderr, "hexforce-replay: %s: write failed\n", o->trajectory_csv);
    return 2;
  }
  printf("hexforce-replay: %ld body states (%.2f cycles at %g Hz) in %s; play with lcm-logplayer\n",
         n, o->cycles, o->rate, o->write_log);
  return 0;
}

/* --- play: LCM out, the drives' side of the bus, recordings ----------------- */

typedef struct {
  lcm_eventlog_t *log;
  int64_t events;
  hexforce_status_t last_status;
  int have_status;
  int64_t status_msgs, safe_seen, estop_seen;
  char last_reason[256];
} lcm_side;

static void on_any(const lcm_recv_buf_t *rb, const char *channel, void *user)
{
  lcm_side *s = user;
  if (s->log) {
    lcm_eventlog_event_t ev = {s->events++, rb->recv_utime, (int32_t)strlen(channel),
                               (int32_t)rb->data_size, (char *)channel, rb->data};
    lcm_eventlog_write_event(s->log, &ev);
  }
  if (!strcmp(channel, "HEXFORCE_STATUS")) {
    hexforce_status_t st;
    if (hexforce_status_t_decode(rb->data, 0, (int)rb->data_size, &st) >= 0) {
      if (s->have_status)
        hexforce_status_t_decode_cleanup(&s->last_status);
      s->last_status = st;
      s->have_status = 1;
      s->status_msgs++;
      s->safe_seen += st.state == HEXFORCE_STATUS_T_SAFE;
      s->estop_seen += st.state == HEXFORCE_STATUS_T_ESTOP;
      snprintf(s->last_reason, sizeof s->last_reason, "%s", st.reason);
    }
  }
}

static const cau_key *command_key;   /* --command-key: sign ENABLE */

static void send_command(lcm_t *lcm, int cmd, const char *reason)
{
  hexforce_command_t c = {.utime = CLK_RealUs(), .command = (int8_t)cmd, .reason = (char *)reason};
  c.counter = c.utime;
  if (command_key && CAU_Sign(command_key, &c) != 0)
    fprintf(stderr, "hexforce-replay: cannot sign the command\n");
  uint8_t buf[256];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  if (n > 0)
    lcm_publish(lcm, "HEXFORCE_COMMAND", buf, (unsigned)n);
}

/* One candump line into the bus record. */
static void record_frame(FILE *rec, const char *ifname, const hf_can_frame *f, int64_t realtime_ns)
{
  if (!rec)
    return;
  cdl_record r;
  r.sec = realtime_ns / 1000000000;
  r.nsec = (int32_t)(realtime_ns % 1000000000);
  snprintf(r.ifname, sizeof r.ifname, "%s", ifname);
  r.frame = *f;
  r.direction = 0;
  char line[96];
  if (CDL_Format(&r, 6, line, sizeof line) > 0)
    fprintf(rec, "%s\n", line);
}

/* Everything one play keeps: the LCM side, the buses and the drives, the
 * recordings, the schedule's progress. */
typedef struct {
  const options *o;
  const pc_scenario *sc;
  const hf_robot *rb;
  const jm_map *map;
  lcm_t *lcm;
  lcm_side side;
  int have_buses;
  drive_buses buses;
  demu drives;
  drive_side drive_side;   /* the drives served on the buses (sim_replay/world/drive_side.h) */
  FILE *rec, *traj;
  long warm, n;          /* states standing first; states in all */
  double period, start;
  long k, published, replies, frames;
  int estop_sent, fault_done, clear_sent, muted;   /* estop_sent, clear_sent: how many */
  int running_seen;      /* the daemon has reported RUNNING once */
  int drives_ready;      /* and every emulated drive has applied torque once (or none is emulated) */
  int64_t seq;           /* of the body states published */
  long late_frames;      /* heard after a newer one (CANT_SetInOrder): recorded, not answered */
  ply_record played;     /* what of the scenario was played: states skipped, the pause as played */
  int have_played;
  /* the daemon's answers (with --record): heard on a thread of their own,
   * written beside the recording at the end */
  answer_listener *listener;
  FILE *answers;
  char answers_path[4096];   /* FILE.answers beside --record FILE */
  ra_seq_map seqs;
  long answers_written, answers_dropped;
  int answers_failed;
  double hold_from, next_enable;
  double held_s;         /* how long the crawl waited at its start pose */
} player;

static int open_file(const char *path, FILE **f)
{
  if (!path)
    return 0;
  *f = fopen(path, "w");
  if (!*f) {
    fprintf(stderr, "hexforce-replay: %s: %s\n", path, strerror(errno));
    return -1;
  }
  return 0;
}

static void player_close(player *p)
{
  if (p->traj)
    fclose(p->traj);
  if (p->rec)
    fclose(p->rec);
  if (p->have_buses)
    BUS_Close(&p->buses, stdout);
  if (p->side.log)
    lcm_eventlog_destroy(p->side.log);
  AL_Free(p->listener);
  if (p->answers)
    fclose(p->answers);
  RA_FreeSeqMap(&p->seqs);
  if (p->have_played)
    PLY_Free(&p->played);
  if (p->side.have_status)
    hexforce_status_t_decode_cleanup(&p->side.last_status);
  if (p->lcm)
    lcm_destroy(p->lcm);
}

/* Every frame heard on a bus goes into the record (a late one is not
 * answered: counted). */
static void heard(void *ctx, int b, const hf_can_frame *f, const cant_rx_meta *meta)
{
  player *p = ctx;
  p->frames++;
  record_frame(p->rec, p->map->buses[b].name, f, meta->rx_realtime_ns);
  if (p->o->emulate && meta->late)
    p->late_frames++;
}

/* The drives' answers the kernel took go into the record too (the recorder
 * does not hear its own socket): a recording is the whole bus, and a
 * torque-only drive's command carries no angle, which the verifier takes
 * from the drive's reports. */
static void sent(void *ctx, int b, const hf_can_frame *f, int n, int64_t stamp)
{
  player *p = ctx;
  p->replies += n;
  for (int i = 0; i < n; i++)
    record_frame(p->rec, p->map->buses[b].name, &f[i], stamp);
}

/* LCM (every message heard goes to the LCM record), the buses, the drives,
 * the recordings. Returns 0, or 2 with the reason printed. */
static int player_open(player *p, const options *o, const pc_scenario *sc, const hf_robot *rb,
                       const jm_map *map)
{
  memset(p, 0, sizeof *p);
  p->o = o; p->sc = sc; p->rb = rb; p->map = map;
  p->lcm = lcm_create(o->lcm_url);
  if (!p->lcm) {
    fprintf(stderr, "hexforce-replay: LCM: cannot open '%s'\n", o->lcm_url);
    return 2;
  }
  if (o->record_lcm) {
    p->side.log = lcm_eventlog_create(o->record_lcm, "w");
    if (!p->side.log) {
      fprintf(stderr, "hexforce-replay: %s: cannot create the LCM log\n", o->record_lcm);
      return 2;
    }
  }
  lcm_subscribe(p->lcm, ".*", on_any, &p->side);
  if (DEMU_Init(&p->drives, map) != 0) {
    fprintf(stderr, "hexforce-replay: a joint's protocol has no drive emulation\n");
    return 2;
  }
  if (o->emulate || o->record) {
    char err[256];
    if (BUS_Open(&p->buses, map, err, sizeof err) != 0) {
      fprintf(stderr, "hexforce-replay: %s\n", err);
      return 2;
    }
    p->have_buses = 1;
    const dsd_hooks hooks = {.ctx = p, .on_heard = heard, .on_answered = NULL, .on_sent = sent};
    DSD_Init(&p->drive_side, &p->buses, &p->drives, o->emulate, &hooks);
  }
  if (open_file(o->record, &p->rec) != 0 || open_file(o->trajectory_csv, &p->traj) != 0)
    return 2;
  if (p->traj)
    trajectory_header(p->traj);
  p->warm = lround(o->warmup * o->rate);
  p->n = p->warm + lround(o->cycles * PC_Period(sc) * o->rate);
  p->period = 1.0 / o->rate;
  if (PLY_Init(&p->played, p->n, p->warm, p->period, o->pause_at, o->pause_for) != 0) {
    fprintf(stderr, "hexforce-replay: out of memory\n");
    return 2;
  }
  p->have_played = 1;
  if (o->record) {
    char err[256];
    if (RA_PathBeside(o->record, p->answers_path, sizeof p->answers_path) != 0) {
      fprintf(stderr, "hexforce-replay: --record %s: the path is too long\n", o->record);
      return 2;
    }
    if (open_file(p->answers_path, &p->answers) != 0)
      return 2;
    fprintf(p->answers, "# hexforce-replay: the daemon's answers (sim_replay/replay/answer_file.h):\n"
                        "# utime state tau[18] kp[18]\n");
    /* room for every tick of the daemon's while the play lasts, twice over */
    const long room = 2 * (p->n + lround((HOLD_MAX_S + o->settle + 10.0) * o->rate));
    if (!(p->listener = AL_Start(o->lcm_url, room, err, sizeof err))) {
      fprintf(stderr, "hexforce-replay: %s\n", err);
      return 2;
    }
  }
  p->start = CLK_MonoS();
  p->hold_from = -1;
  return 0;
}

/* The next body state, when it is due: published (unless paused), and
 * its joint angles are what the drives report from now on. */
static void publish_due_state(player *p, double now)
{
  const options *o = p->o;
  if (p->k >= p->n || now < p->start + p->k * p->period)
    return;
  if (!p->running_seen && p->side.have_status && p->side.last_status.state == HEXFORCE_STATUS_T_RUNNING)
    p->running_seen = 1;
  /* and the drives it emulates all live (CiA 402 ones walk their state
   * machine after the enable: in a loaded guest that took most of a
   * crawl, whose ticks then had nothing to judge) */
  if (!p->drives_ready && (!o->emulate || DEMU_AllApplying(&p->drives)))
    p->drives_ready = 1;
  /* --enable: the crawl starts once the daemon is RUNNING; until then the
   * robot keeps standing at the start pose and the clock waits with it */
  const int held = o->enable && p->k >= p->warm && !(p->running_seen && p->drives_ready) &&
                   (p->hold_from < 0 || now - p->hold_from < HOLD_MAX_S);
  if (held) {
    if (p->hold_from < 0)
      p->hold_from = now;
    p->held_s += p->period;
    p->start += p->period;
  }
  const long k = held ? (p->warm > 0 ? p->warm - 1 : 0) : p->k;
  const double tk = k < p->warm || held ? 0.0 : (k - p->warm) * p->period;   /* crawl time */
  /* the pause in the player's waking time: a stall does not shorten it */
  const int paused = PLY_Handle(&p->played, k, tk, now);
  hexforce_body_state_t m;
  pc_state st;
  crawl_message(p->sc, p->rb, tk, ++p->seq, &m, &st);
  if (p->answers && RA_NoteSeq(&p->seqs, p->seq, lround(tk * o->rate)) != 0)
    p->answers_failed = 1;
  double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
  kin_status ks[HF_LEGS];
  int bad[HF_LEGS];
  KIN_InverseAll(p->rb, (const double(*)[3])st.problem.feet, q, jac, ks, bad);
  for (int i = 0; i < JM_MOTORS; i++)
    DEMU_SetJointPosition(&p->drives, i, q[i / 3][i % 3]);
  if (!paused) {
    uint8_t buf[2048];
    const int len = hexforce_body_state_t_encode(buf, 0, sizeof buf, &m);
    lcm_publish(p->lcm, "HEXFORCE_BODY_STATE", buf, (unsigned)len);
    p->published++;
    if (p->traj && k >= p->warm && !held)
      trajectory_row(p->traj, tk, &st);
  }
  if (held)
    return;
  p->k++;
  /* a late wake-up skips states rather than bursting them (counted: a
   * stall can skip a whole phase, and the run then says so) */
  const long next = p->k;
  const double late = now - (p->start + (double)k * p->period);
  while (p->k < p->n && CLK_MonoS() >= p->start + (p->k + 1) * p->period)
    p->k++;
  PLY_Late(&p->played, p->k - next, late, (double)(p->k - p->warm) * p->period);
}

/* The operator's commands and the drive faults the options schedule, at
 * crawl time t. */
static void run_schedule(player *p, double t)
{
  const options *o = p->o;
  /* enable once the daemon has fresh input (else it would go SAFE: stale) */
  /* and again every 0.5 s until it reports RUNNING: a datagram can be lost */
  const double now = CLK_MonoS();
  if (o->enable && p->published >= 5 && !p->running_seen && now >= p->next_enable &&
      (p->hold_from < 0 || now - p->hold_from < HOLD_MAX_S)) {
    send_command(p->lcm, HEXFORCE_COMMAND_T_ENABLE, "hexforce-replay: start of the crawl");
    p->next_enable = now + 0.5;
  }
  /* the e-stop as an operator's tool sends it: again every 0.1 s until
   * the daemon reports ESTOP (a daemon that falls behind drops whole
   * bursts of datagrams, and one e-stop among them was seen lost), at most
   * ten times */
  const int estopped = p->side.have_status && p->side.last_status.state == HEXFORCE_STATUS_T_ESTOP;
  if (p->estop_sent < 10 && !estopped && o->estop_at >= 0 && t >= o->estop_at + 0.1 * p->estop_sent) {
    send_command(p->lcm, HEXFORCE_COMMAND_T_ESTOP, "hexforce-replay: e-stop test");
    p->estop_sent++;
  }
  /* ten times, 0.1 s apart, as an operator's tool retries until it sees
   * the state change: a datagram can be lost (in the TCG guest a daemon
   * that falls behind drops whole bursts); the daemon resets only drives
   * that are still latched, so a repeat that finds none sends nothing */
  if (p->clear_sent < 10 && o->clear_fault_at >= 0 && t >= o->clear_fault_at + 0.1 * p->clear_sent) {
    send_command(p->lcm, HEXFORCE_COMMAND_T_CLEAR_FAULT, "hexforce-replay: fault cleared");
    p->clear_sent++;
  }
  if (!p->muted && o->mute_motor >= 0 && o->mute_at >= 0 && t >= o->mute_at) {
    DEMU_Mute(&p->drives, o->mute_motor, 1);
    p->muted = 1;
  }
  if (!p->fault_done && o->fault_motor >= 0 && o->fault_at >= 0 && t >= o->fault_at) {
    DEMU_InjectFault(&p->drives, o->fault_motor);   /* once: a fault reset then clears it */
    p->fault_done = 1;
  }
}

/* Every 100 ms: bus maintenance, and the drives' heartbeats (10 Hz). */
static void maintain(player *p, double now)
{
  if (p->o->emulate && p->have_buses)
    DSD_Maintain(&p->drive_side, now);
}

/* Waits for the buses or LCM until the next state is due, and serves them. */
static void wait_and_serve(player *p)
{
  const int lcm_fd = lcm_get_fileno(p->lcm);
  const double wait = p->k >= p->n ? 0.01 : p->start + p->k * p->period - CLK_MonoS();
  drive_side none = {0};   /* LCM alone: no buses (--write-log's schedule has none either) */
  if (DSD_Wait(p->have_buses ? &p->drive_side : &none, &lcm_fd, 1, wait) & 1u)
    lcm_handle(p->lcm);
}

/* The play is over: what each bus's socket still holds, recorded (not
 * answered), bus after bus at once, so that the recording's buses end
 * together: in a loaded guest a socket last read 73 ms before another's
 * left its bus's tail out, and the verifier took the ticks after it for
 * incomplete ones. */
static void record_backlog(player *p)
{
  /* round after round over every bus until one finds them all empty
   * (bounded: the daemon goes on sending meanwhile, a tick at a time) */
  int any = 1;
  for (int round = 0; any && p->have_buses && round < 1000; round++) {
    any = 0;
    for (int b = 0; b < p->map->nbus; b++)
      any |= DSD_Drain(&p->drive_side, b) > 0;
  }
}

static void print_summary(const player *p)
{
  const options *o = p->o;
  printf("hexforce-replay: played %ld of %ld body states (%.2f cycles at %g Hz) in %.2f s; "
         "%ld frames seen on the bus, %ld replies sent%s\n",
         p->published, p->n, o->cycles, o->rate, CLK_MonoS() - p->start, p->frames, p->replies,
         p->buses.reopened ? "; an interface reopened afresh" : "");
  if (p->held_s > 0)
    printf("hexforce-replay: the crawl waited %.2f s at its start pose for RUNNING and every drive%s\n",
           p->held_s, p->running_seen && p->drives_ready ? "" : " (gave up: not both seen)");
  if (p->late_frames)
    printf("hexforce-replay: %ld frame(s) heard after a newer one of their id: recorded, not handed to "
           "the drives\n", p->late_frames);
  if (p->answers)
    printf("hexforce-replay: %ld ticks of the daemon's answers recorded (%s), %ld lost\n",
           p->answers_written, p->answers_path, p->answers_dropped);
  if (!p->side.have_status) {
    printf("hexforced: no status message seen (is it running, on the same LCM URL?)\n");
    return;
  }
  const hexforce_status_t *s = &p->side.last_status;
  static const char *const states[] = {"IDLE", "RUNNING", "SAFE", "ESTOP"};
  printf("hexforced (last status): %s (%s); %lld ticks, %lld overruns, wake-up p50 %.0f us, "
         "p99 %.0f us, max %.0f us; %lld body states received, %lld rejected\n",
         s->state >= 0 && s->state < 4 ? states[s->state] : "?", s->reason,
         (long long)s->ticks, (long long)s->overruns, s->wake_p50_us, s->wake_p99_us,
         s->wake_max_us, (long long)s->inputs_received,
         (long long)(s->inputs_received - s->inputs_used - s->inputs_superseded));
}

/* Plays the crawl in real time until the last state and the settle time
 * are over (or a signal); in pause[] the pause's window as played (crawl
 * time; see PLY_Pause). Returns 0, or 2 on a set-up error. */
static int play(const options *o, const pc_scenario *sc, const hf_robot *rb, const jm_map *map,
                double *crawl_start, double pause[2])
{
  player p;
  const int rc = player_open(&p, o, sc, rb, map);
  if (rc != 0) {
    player_close(&p);
    return rc;
  }
  while (!CLI_stop) {
    const double now = CLK_MonoS();
    const double t = now - p.start - o->warmup;   /* events count from the crawl's start */
    publish_due_state(&p, now);
    run_schedule(&p, t);
    if (p.k >= p.n && now >= p.start + p.n * p.period + o->settle)
      break;
    maintain(&p, now);
    wait_and_serve(&p);
  }
  record_backlog(&p);
  if (p.rec) {
    fclose(p.rec);
    p.rec = NULL;
  }
  if (p.have_buses) {
    BUS_Close(&p.buses, stdout);
    p.have_buses = 0;
  }
  if (p.listener) {
    p.answers_written = AL_StopAndWrite(p.listener, &p.seqs, p.answers, &p.answers_dropped);
    p.answers_failed |= p.answers_written < 0;
  }
  print_summary(&p);
  /* where a stall made the play depart from the scenario, the run says so
   * (tests/daemon/test_integration.py plays such a run once more) */
  PLY_Report(&p.played, sc, rb, o->cycles * PC_Period(sc), o->recover_s, stdout);
  PLY_Pause(&p.played, &pause[0], &pause[1]);
  if (p.answers_failed) {
    fprintf(stderr, "hexforce-replay: %s: the daemon's answers could not be written in full\n",
            p.answers_path);
    player_close(&p);
    return 2;
  }
  /* the recording's clock (CLOCK_REALTIME) at crawl time 0, for the verifier */
  *crawl_start = p.start + o->warmup + (double)CLK_RealNs() * 1e-9 - CLK_MonoS();
  player_close(&p);
  return 0;
}

/* What the verifier may expect of the run: RUNNING over the whole crawl
 * except where the schedule injects a fault, each window as long as the
 * daemon is meant to stay out (to the end, unless auto_recover and the
 * fault's end let it return, within --recover-s). */
static void declare_windows(const options *o, const hf_daemon_settings *set, const pc_scenario *sc,
                            const double pause[2], rv_options *vo)
{
  vo->crawl_seconds = o->cycles * PC_Period(sc);
  const double back = set->auto_recover ? o->recover_s : INFINITY;
  if (o->pause_at >= 0)   /* as played: a pause that never began or ended is reported by play */
    RV_AddWindow(vo, isfinite(pause[0]) ? pause[0] : o->pause_at, pause[1] + back,
                 o->pause_for > set->input_timeout_s, "the input paused (--pause-at)");
  if (o->estop_at >= 0)   /* ESTOP sends no setpoints: the crawl's end is its start */
    RV_AddWindow(vo, o->estop_at, INFINITY, 0, "the e-stop (--estop-at)");
  if (o->mute_motor >= 0 && o->mute_at >= 0)
    RV_AddWindow(vo, o->mute_at, INFINITY, 1, "a drive muted (--mute-at)");
  if (o->fault_motor >= 0 && o->fault_at >= 0)
    RV_AddWindow(vo, o->fault_at,
                 o->clear_fault_at >= o->fault_at ? o->clear_fault_at + 1.0 + back : INFINITY, 1,
                 "a drive fault (--fault-at)");
}

int main(int argc, char **argv)
{
  options o;
  const int prc = parse(argc, argv, &o);
  if (prc >= 0)
    return prc;
  char err[512];
  static hf_config cfg;
  if (RCFG_LoadConfig(o.config, &cfg, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-replay: %s\n", err);
    return 2;
  }
  if (!cfg.have_joint_map) {
    fprintf(stderr, "hexforce-replay: %s: joints: missing: the replay needs the joint map\n", o.config);
    return 2;
  }
  const hf_robot robot = cfg.robot;
  const jm_map map = cfg.map;
  const hf_daemon_settings set = cfg.daemon;
  pc_scenario sc;
  PC_SetPaperDefaults(&sc);
  if (o.scenario_path && SCF_Load(o.scenario_path, &sc, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-replay: %s\n", err);
    return 2;
  }
  static cau_key key;
  if (o.command_key) {
    if (CAU_LoadKey(o.command_key, &key, err, sizeof err) != 0) {
      fprintf(stderr, "hexforce-replay: --command-key: %s\n", err);
      return 2;
    }
    command_key = &key;
  }
  CLI_CatchStopSignals(0);
  /* upstream in real time: a stalled sender makes the input jump, so take
   * the real-time scheduler where permitted (quietly: it is a test tool) */
  if (!o.write_log && !o.verify_file) {
    struct sched_param sp = {.sched_priority = 40};
    sched_setscheduler(0, SCHED_FIFO, &sp);
  }
  if (o.write_log)
    return write_log(&o, &sc, &robot);
  double crawl_start = NAN;
  double pause[2] = {o.pause_at, o.pause_at + o.pause_for};   /* as asked, unless played */
  if (!o.verify_file) {
    const int rc = play(&o, &sc, &robot, &map, &crawl_start, pause);
    if (rc != 0 || !o.verify)
      return rc;
  }
  rv_options vo;
  RV_SetDefaults(&vo);
  vo.rate = o.rate;
  vo.max_gap = o.max_gap;
  vo.max_incomplete = o.max_incomplete;
  vo.damping_kd = set.damping_kd;
  vo.forces_csv = o.forces_csv;
  declare_windows(&o, &set, &sc, pause, &vo);
  vo.crawl_start = crawl_start;
  char answers[4096];
  if (o.answers) {
    vo.answers = o.answers;
  } else if (!o.verify_file) {
    if (RA_PathBeside(o.record, answers, sizeof answers) != 0) {
      fprintf(stderr, "hexforce-replay: --record %s: the path is too long\n", o.record);
      return 2;
    }
    vo.answers = answers;
  }
  rv_report rep;
  if (RV_VerifyFile(o.verify_file ? o.verify_file : o.record, &robot, &map, &sc, &vo, &rep, err,
                    sizeof err) != 0) {
    fprintf(stderr, "hexforce-replay: %s\n", err);
    return 2;
  }
  RV_Print(&rep, &robot, stdout);
  return rep.failed_checks ? 1 : 0;
}
