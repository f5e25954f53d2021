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
 *   record   the bus as a candump log (--record FILE) and every LCM message
 *            (the daemon's output) as an LCM log (--record-lcm FILE);
 *   verify   decode every setpoint frame of a candump log, recover the
 *            joint torques and the foot forces (f = -J^-T tau at the
 *            commanded angles) and check them against the scenario.
 *
 * Exit status: 0 when every check passed (or nothing was verified), 1 when
 * a check failed, 2 on a usage, configuration or I/O error.
 */
#define _GNU_SOURCE   /* SO_RCVBUFFORCE */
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
#include <sys/socket.h>
#include <time.h>

#include "config/robot_config.h"
#include "control/kinematics.h"
#include "drivers/can_transport.h"
#include "drivers/candump.h"
#include "hexforce_body_state_t.h"
#include "hexforce_command_t.h"
#include "hexforce_status_t.h"
#include "sim_replay/paper_crawl.h"
#include "sim_replay/replay_verify.h"
#include "sim_replay/scenario_file.h"
#include "daemon/command_auth.h"

typedef struct {
  const char *config, *scenario_path, *lcm_url, *record, *record_lcm, *write_log, *verify_file;
  const char *forces_csv, *trajectory_csv, *command_key;
  double rate, cycles, pause_at, pause_for, estop_at, mute_at, settle, warmup, fault_at;
  double clear_fault_at;
  int emulate, enable, verify, mute_motor, fault_motor;
  double max_gap;
} options;

static volatile sig_atomic_t interrupted;
static void on_signal(int sig)
{
  (void)sig;
  interrupted = 1;
}

static double mono(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static void usage(FILE *f)
{
  fprintf(f,
    "usage: hexforce-replay --config ROBOT.yaml [--scenario FILE] [--rate HZ] [--cycles N]\n"
    "         [--lcm-url URL] [--enable] [--emulate] [--record FILE] [--record-lcm FILE]\n"
    "         [--verify] [--forces-csv FILE] [--trajectory-csv FILE]\n"
    "         [--pause-at T:DUR] [--estop-at T] [--clear-fault-at T] [--mute-at MOTOR:T]\n"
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
    "  --forces-csv F    per tick: the forces recovered from the bus (verify)\n"
    "  --trajectory-csv F  per body state: t, x, y, z, heading, phase (play)\n"
    "  --pause-at T:DUR  stop publishing at T s for DUR s (stale input)\n"
    "  --estop-at T      send an ESTOP command at T s\n"
    "  --clear-fault-at T  send a CLEAR_FAULT command (signed with --command-key) at T s,\n"
    "                    and again every 0.1 s until T + 0.9 s (a datagram can be lost)\n"
    "  --mute-at M:T     motor M (0..17) stops answering at T s (CiA 402: no PDOs,\n"
    "                    no heartbeat)\n"
    "  --fault-at M:T    CiA 402 motor M drops to fault (statusword 0x0008) at T s,\n"
    "                    until a fault reset\n"
    "  --settle S        keep emulating and recording S s after the last state (0.3)\n"
    "  --warmup S        first S s standing at the crawl's start pose (0): the robot\n"
    "                    stands before it walks\n"
    "  --max-gap-ms MS   verify: largest gap between two setpoints of a motor (50,\n"
    "                    the daemon's default input timeout)\n");
}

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
  for (int i = 1; i < argc; i++) {
    const char *a = argv[i];
    const char *v = i + 1 < argc ? argv[i + 1] : NULL;
#define ARG(name) (!strcmp(a, name) && v && (i++, 1))
    if (ARG("--config")) o->config = v;
    else if (ARG("--scenario")) o->scenario_path = v;
    else if (ARG("--lcm-url")) o->lcm_url = v;
    else if (ARG("--record")) o->record = v;
    else if (ARG("--record-lcm")) o->record_lcm = v;
    else if (ARG("--write-log")) o->write_log = v;
    else if (ARG("--verify-log")) o->verify_file = v;
    else if (ARG("--forces-csv")) o->forces_csv = v;
    else if (ARG("--command-key")) o->command_key = v;
    else if (ARG("--trajectory-csv")) o->trajectory_csv = v;
    else if (ARG("--rate")) o->rate = atof(v);
    else if (ARG("--cycles")) o->cycles = atof(v);
    else if (ARG("--settle")) o->settle = atof(v);
    else if (ARG("--warmup")) o->warmup = atof(v);
    else if (ARG("--estop-at")) o->estop_at = atof(v);
    else if (ARG("--clear-fault-at")) o->clear_fault_at = atof(v);
    else if (ARG("--max-gap-ms")) o->max_gap = atof(v) * 1e-3;
    else if (ARG("--pause-at")) {
      if (sscanf(v, "%lf:%lf", &o->pause_at, &o->pause_for) != 2 || o->pause_for <= 0) {
        fprintf(stderr, "hexforce-replay: --pause-at %s: expected T:DUR\n", v);
        return -1;
      }
    } else if (ARG("--mute-at")) {
      if (sscanf(v, "%d:%lf", &o->mute_motor, &o->mute_at) != 2 || o->mute_motor < 0 ||
          o->mute_motor > 17) {
        fprintf(stderr, "hexforce-replay: --mute-at %s: expected MOTOR(0..17):T\n", v);
        return -1;
      }
    } else if (ARG("--fault-at")) {
      if (sscanf(v, "%d:%lf", &o->fault_motor, &o->fault_at) != 2 || o->fault_motor < 0 ||
          o->fault_motor > 17) {
        fprintf(stderr, "hexforce-replay: --fault-at %s: expected MOTOR(0..17):T\n", v);
        return -1;
      }
    } else if (!strcmp(a, "--emulate")) o->emulate = 1;
    else if (!strcmp(a, "--enable")) o->enable = 1;
    else if (!strcmp(a, "--verify")) o->verify = 1;
    else if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
      usage(stdout);
      exit(0);
    } else {
      fprintf(stderr, "hexforce-replay: unknown or incomplete argument '%s'\n", a);
      usage(stderr);
      return -1;
    }
#undef ARG
  }
  if (!o->config) {
    fprintf(stderr, "hexforce-replay: --config ROBOT.yaml is needed\n");
    return -1;
  }
  if (!(o->rate >= 10 && o->rate <= 2000) || !(o->cycles > 0 && o->cycles <= 1000)) {
    fprintf(stderr, "hexforce-replay: --rate 10..2000 and --cycles > 0, please\n");
    return -1;
  }
  if (o->verify && !o->record) {
    fprintf(stderr, "hexforce-replay: --verify checks the recording: give --record FILE\n");
    return -1;
  }
  return 0;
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

static int write_log(const options *o, const pc_scenario *sc, const hf_robot *rb)
{
  lcm_eventlog_t *log = lcm_eventlog_create(o->write_log, "w");
  if (!log) {
    fprintf(stderr, "hexforce-replay: %s: cannot create the LCM log\n", o->write_log);
    return 2;
  }
  const long n = lround(o->cycles * PC_Period(sc) * o->rate);
  uint8_t buf[2048];
  for (long k = 0; k < n; k++) {
    hexforce_body_state_t m;
    pc_state st;
    crawl_message(sc, rb, k / o->rate, k + 1, &m, &st);
    const int len = hexforce_body_state_t_encode(buf, 0, sizeof buf, &m);
    lcm_eventlog_event_t ev = {k, 1000000000000LL + (int64_t)(k * 1e6 / o->rate), 19, len,
                               (char *)"HEXFORCE_BODY_STATE", buf};
    if (len < 0 || lcm_eventlog_write_event(log, &ev) != 0) {
      fprintf(stderr, "hexforce-replay: %s: write failed\n", o->write_log);
      lcm_eventlog_destroy(log);
      return 2;
    }
  }
  lcm_eventlog_destroy(log);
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
  struct timespec wall;
  clock_gettime(CLOCK_REALTIME, &wall);
  hexforce_command_t c = {.utime = (int64_t)wall.tv_sec * 1000000 + wall.tv_nsec / 1000,
                          .command = (int8_t)cmd, .reason = (char *)reason};
  c.counter = c.utime;
  if (command_key && CAU_Sign(command_key, &c) != 0)
    fprintf(stderr, "hexforce-replay: cannot sign the command\n");
  uint8_t buf[256];
  const int n = hexforce_command_t_encode(buf, 0, sizeof buf, &c);
  if (n > 0)
    lcm_publish(lcm, "HEXFORCE_COMMAND", buf, (unsigned)n);
}

/* The drive's reply to an MIT command (or FC): position = the command's,
 * velocity 0, torque = the command's. */
static int mit_reply(const jm_motor *m, const hf_can_frame *cmd, hf_can_frame *reply)
{
  memset(reply, 0, sizeof *reply);
  reply->id = m->motor.master_id;
  reply->len = (uint8_t)(m->reply_bytes == 8 ? 8 : 6);
  reply->data[0] = (uint8_t)m->motor.node_id;
  const uint8_t *d = cmd->data;
  const int special = d[0] == 0xFF && d[1] == 0xFF && d[2] == 0xFF && d[6] == 0xFF;
  if (special && d[7] != 0xFC)
    return 0;   /* exit motor mode, set zero: no reply */
  reply->data[1] = special ? 0x80 : d[0];
  reply->data[2] = special ? 0x00 : d[1];
  reply->data[3] = 0x7F;
  const unsigned tau = special ? 0x7FF : (((unsigned)d[6] & 0xF) << 8) | d[7];
  reply->data[4] = (uint8_t)(0xF0 | (tau >> 8));
  reply->data[5] = (uint8_t)(tau & 0xFF);
  return 1;
}

/* A CiA 402 drive as the emulator keeps it. */
typedef struct {
  uint8_t nmt;          /* 0x7F pre-operational, 0x05 operational, 0x04 stopped */
  uint16_t statusword;  /* 0x40 switch on disabled, 0x21 ready, 0x23 switched on, 0x27 enabled */
  uint16_t controlword;
  int16_t torque;       /* per mille, as commanded */
  int mode;             /* 0x6060 as written */
} cia_drive;

/* The statusword after controlword cw (design.md section 5). */
static uint16_t cia_next_statusword(uint16_t sw, uint16_t prev_cw, uint16_t cw)
{
  if ((sw & 0x4F) == 0x08)   /* fault: only a rising edge on bit 7 leaves it */
    return (cw & 0x80) && !(prev_cw & 0x80) ? 0x40 : sw;
  if (!(cw & 0x02))
    return 0x40;   /* disable voltage */
  if ((cw & 0x87) == 0x06)
    return 0x21;   /* shutdown: ready to switch on */
  if ((cw & 0x8F) == 0x07)
    return (sw == 0x21 || sw == 0x23 || sw == 0x27) ? 0x23 : sw;   /* switch on */
  if ((cw & 0x8F) == 0x0F)
    return sw == 0x23 || sw == 0x27 ? 0x27 : sw == 0x21 ? 0x23 : sw;   /* enable operation */
  return sw;
}

static void put_le(uint8_t *p, uint32_t v, int n)
{
  for (int i = 0; i < n; i++)
    p[i] = (uint8_t)(v >> (8 * i));
}

/* Writes a frame the emulator sent into the bus record (the recorder does
 * not hear its own socket). */
static void record_sent(FILE *rec, const char *ifname, const hf_can_frame *f)
{
  if (!rec)
    return;
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  cdl_record r;
  r.sec = ts.tv_sec;
  r.nsec = (int32_t)ts.tv_nsec;
  snprintf(r.ifname, sizeof r.ifname, "%s", ifname);
  r.frame = *f;
  r.direction = 0;
  char line[96];
  if (CDL_Format(&r, 6, line, sizeof line) > 0)
    fprintf(rec, "%s\n", line);
}

/* The recorder must not lose frames when it is late (the VM stalls it):
 * a large receive buffer, forced where permitted. */
static void big_receive_buffer(cant_bus *b)
{
  const int size = 4 << 20;
  if (setsockopt(CANT_Fd(b), SOL_SOCKET, SO_RCVBUFFORCE, &size, sizeof size) != 0)
    setsockopt(CANT_Fd(b), SOL_SOCKET, SO_RCVBUF, &size, sizeof size);
}

static int play(const options *o, const pc_scenario *sc, const hf_robot *rb, const jm_map *map)
{
  lcm_t *lcm = lcm_create(o->lcm_url);
  if (!lcm) {
    fprintf(stderr, "hexforce-replay: LCM: cannot open '%s'\n", o->lcm_url);
    return 2;
  }
  lcm_side side;
  memset(&side, 0, sizeof side);
  if (o->record_lcm) {
    side.log = lcm_eventlog_create(o->record_lcm, "w");
    if (!side.log) {
      fprintf(stderr, "hexforce-replay: %s: cannot create the LCM log\n", o->record_lcm);
      lcm_destroy(lcm);
      return 2;
    }
  }
  lcm_subscribe(lcm, ".*", on_any, &side);

  cant_bus *bus[JM_MAX_BUSES] = {0};
  uint32_t bus_ids[JM_MAX_BUSES][CANT_MAX_FILTERS];
  int bus_nids[JM_MAX_BUSES] = {0};
  double down_since[JM_MAX_BUSES];
  int maintain_rc[JM_MAX_BUSES] = {0};
  long reopened = 0;
  for (int b = 0; b < JM_MAX_BUSES; b++)
    down_since[b] = -1;
  FILE *rec = NULL;
  if (o->emulate || o->record) {
    for (int b = 0; b < map->nbus; b++) {
      /* the drives hear the commands of their own ids */
      uint32_t ids[CANT_MAX_FILTERS];
      int nids = 0, cia = 0;
      for (int m = 0; m < JM_MOTORS; m++) {
        const jm_motor *jm = &map->motors[m];
        if (jm->bus != b || nids + 2 > CANT_MAX_FILTERS)
          continue;
        if (jm->driver == &MOT_DRIVER_CIA402) {
          ids[nids++] = 0x200 + jm->motor.node_id;   /* RPDO1 */
          ids[nids++] = 0x600 + jm->motor.node_id;   /* SDO requests */
          cia = 1;
        } else {
          ids[nids++] = jm->motor.node_id;
        }
      }
      if (cia && nids + 2 <= CANT_MAX_FILTERS) {
        ids[nids++] = 0x000;   /* NMT */
        ids[nids++] = 0x080;   /* SYNC */
      }
      char err[256];
      memcpy(bus_ids[b], ids, sizeof ids);
      bus_nids[b] = nids;
      bus[b] = CANT_Open(map->buses[b].name, ids, nids, err, sizeof err);
      if (!bus[b]) {
        fprintf(stderr, "hexforce-replay: %s\n", err);
        return 2;
      }
      big_receive_buffer(bus[b]);
    }
  }
  if (o->record) {
    rec = fopen(o->record, "w");
    if (!rec) {
      fprintf(stderr, "hexforce-replay: %s: %s\n", o->record, strerror(errno));
      return 2;
    }
  }
  FILE *traj = NULL;
  if (o->trajectory_csv) {
    traj = fopen(o->trajectory_csv, "w");
    if (!traj) {
      fprintf(stderr, "hexforce-replay: %s: %s\n", o->trajectory_csv, strerror(errno));
      return 2;
    }
    fprintf(traj, "t,x,y,z,heading,phase,delta\n");
  }

  const long warm = lround(o->warmup * o->rate);
  const long n = warm + lround(o->cycles * PC_Period(sc) * o->rate);
  const double period = 1.0 / o->rate;
  const double start = mono();
  long k = 0, published = 0, replies = 0, frames = 0;
  int estop_sent = 0, enable_sent = 0, fault_done = 0, clear_sent = 0;
  cia_drive drive[JM_MOTORS];
  for (int m = 0; m < JM_MOTORS; m++)
    drive[m] = (cia_drive){0x7F, 0x40, 0, 0, 0};
  double cur_q[JM_MOTORS] = {0};   /* joint angles of the state last sent */
  double next_heartbeat = 0;
  const int lcm_fd = lcm_get_fileno(lcm);
  uint8_t buf[2048];
  while (!interrupted) {
    const double now = mono();
    const double t = now - start - o->warmup;   /* events count from the crawl's start */
    if (k < n && now >= start + k * period) {
      const double tk = k < warm ? 0.0 : (k - warm) * period;   /* crawl time */
      const int paused = o->pause_at >= 0 && tk >= o->pause_at && tk < o->pause_at + o->pause_for;
      hexforce_body_state_t m;
      pc_state st;
      crawl_message(sc, rb, tk, k + 1, &m, &st);
      {
        double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
        kin_status ks[HF_LEGS];
        int bad[HF_LEGS];
        KIN_InverseAll(rb, (const double(*)[3])st.problem.feet, q, jac, ks, bad);
        memcpy(cur_q, q, sizeof cur_q);
      }
      if (!paused) {
        const int len = hexforce_body_state_t_encode(buf, 0, sizeof buf, &m);
        lcm_publish(lcm, "HEXFORCE_BODY_STATE", buf, (unsigned)len);
        published++;
        if (traj && k >= warm)
          fprintf(traj, "%.6f,%.6f,%.6f,%.6f,%.6f,%s,%.6f\n", tk, st.body[0], st.body[1], st.body[2],
                  st.heading, PC_PhaseName(st.phase), st.delta);
      }
      k++;
      /* a late wake-up skips states rather than bursting them */
      while (k < n && mono() >= start + (k + 1) * period)
        k++;
    }
    /* enable once the daemon has fresh input (else it would go SAFE: stale) */
    if (o->enable && !enable_sent && published >= 5) {
      send_command(lcm, HEXFORCE_COMMAND_T_ENABLE, "hexforce-replay: start of the crawl");
      enable_sent = 1;
    }
    if (!estop_sent && o->estop_at >= 0 && t >= o->estop_at) {
      send_command(lcm, HEXFORCE_COMMAND_T_ESTOP, "hexforce-replay: e-stop test");
      estop_sent = 1;
    }
    /* ten times, 0.1 s apart, as an operator's tool retries until it sees
     * the state change: a datagram can be lost (in the TCG guest a daemon
     * that falls behind drops whole bursts); the daemon resets only drives
     * that are still latched, so a repeat that finds none sends nothing */
    if (clear_sent < 10 && o->clear_fault_at >= 0 && t >= o->clear_fault_at + 0.1 * clear_sent) {
      send_command(lcm, HEXFORCE_COMMAND_T_CLEAR_FAULT, "hexforce-replay: fault cleared");
      clear_sent++;
    }
    if (k >= n && now >= start + n * period + o->settle)
      break;
    if (o->emulate && bus[0] && now >= next_heartbeat) {   /* CiA 402 heartbeats, 10 Hz */
      next_heartbeat = now + 0.1;
      for (int b = 0; b < map->nbus; b++) {
        maintain_rc[b] = CANT_Maintain(bus[b]);   /* an interface that came back: reopen */
        if (maintain_rc[b] == 1)
          big_receive_buffer(bus[b]);
        /* still down 0.3 s on: open it afresh (seen in the VM: a socket
         * that Maintain could not bring back after a down/up) */
        if (!CANT_Stats(bus[b])->down) {
          down_since[b] = -1;
        } else if (down_since[b] < 0) {
          down_since[b] = now;
        } else if (now - down_since[b] > 0.3) {
          char err[256];
          cant_bus *fresh = CANT_Open(map->buses[b].name, bus_ids[b], bus_nids[b], err, sizeof err);
          if (fresh) {
            CANT_Close(bus[b]);
            bus[b] = fresh;
            big_receive_buffer(fresh);
            down_since[b] = -1;
            reopened++;
          }
        }
      }
      for (int b = 0; b < map->nbus; b++) {
        hf_can_frame hb[JM_MOTORS];
        int nhb = 0;
        for (int m = 0; m < JM_MOTORS; m++) {
          const jm_motor *jm = &map->motors[m];
          if (jm->bus != b || jm->driver != &MOT_DRIVER_CIA402 ||
              (o->mute_motor == m && o->mute_at >= 0 && t >= o->mute_at))
            continue;
          memset(&hb[nhb], 0, sizeof hb[nhb]);
          hb[nhb].id = 0x700 + jm->motor.node_id;
          hb[nhb].len = 1;
          hb[nhb].data[0] = drive[m].nmt;
          nhb++;
        }
        if (nhb > 0)
          CANT_Send(bus[b], hb, nhb);
      }
    }
    /* wait for the bus or LCM until the next state is due */
    struct pollfd pf[JM_MAX_BUSES + 1];
    int np = 0;
    int pf_bus[JM_MAX_BUSES + 1];
    for (int b = 0; bus[0] && b < map->nbus; b++) {
      /* a bus that is down is left to the 100 ms maintenance: its socket
       * may report POLLERR on every poll, and this process runs SCHED_FIFO */
      if (CANT_Stats(bus[b])->down)
        continue;
      pf_bus[np] = b;
      pf[np++] = (struct pollfd){CANT_Fd(bus[b]), POLLIN, 0};
    }
    pf_bus[np] = -1;
    pf[np++] = (struct pollfd){lcm_fd, POLLIN, 0};
    double wait = start + k * period - mono();
    if (k >= n)
      wait = 0.01;
    int ms = wait > 0 ? (int)(wait * 1000) : 0;
    poll(pf, (nfds_t)np, ms);
    for (int i = 0; i < np; i++) {
      /* POLLERR too: an interface that went down leaves an error on the
       * socket that only a read clears */
      if (!(pf[i].revents & (POLLIN | POLLERR)))
        continue;
      if (pf[i].fd == lcm_fd) {
        lcm_handle(lcm);
        continue;
      }
      const int b = pf_bus[i];
      hf_can_frame in[CANT_MAX_BATCH];
      cant_rx_meta meta[CANT_MAX_BATCH];
      const int got = CANT_Receive(bus[b], in, meta, CANT_MAX_BATCH);
      hf_can_frame out[CANT_MAX_BATCH];
      int nout = 0;
      for (int f = 0; f < got; f++) {
        frames++;
        if (rec) {
          cdl_record r;
          const int64_t ns = meta[f].rx_realtime_ns;
          r.sec = ns / 1000000000;
          r.nsec = (int32_t)(ns % 1000000000);
          snprintf(r.ifname, sizeof r.ifname, "%s", map->buses[b].name);
          r.frame = in[f];
          r.direction = 0;
          char line[96];
          if (CDL_Format(&r, 6, line, sizeof line) > 0)
            fprintf(rec, "%s\n", line);
        }
        if (!o->emulate)
          continue;
        const uint32_t id = in[f].id & CANF_SFF_MASK;
        for (int m = 0; m < JM_MOTORS; m++) {
          const jm_motor *jm = &map->motors[m];
          if (jm->bus != b)
            continue;
          const int muted = o->mute_motor == m && o->mute_at >= 0 && t >= o->mute_at;
          const uint32_t node = jm->motor.node_id;
          if (jm->driver == &MOT_DRIVER_MIT) {
            if (node != id || in[f].len != 8)
              continue;
            if (!muted && nout < CANT_MAX_BATCH && mit_reply(jm, &in[f], &out[nout]))
              nout++;
            break;
          }
          cia_drive *dv = &drive[m];
          const uint8_t *d = in[f].data;
          if (id == 0x000 && in[f].len >= 2 && (d[1] == 0 || d[1] == node)) {   /* NMT */
            dv->nmt = d[0] == 0x01 ? 0x05 : d[0] == 0x80 ? 0x7F : d[0] == 0x02 ? 0x04 : dv->nmt;
            if (d[0] == 0x81 || d[0] == 0x82)
              *dv = (cia_drive){0x7F, 0x40, 0, 0, 0};   /* reset */
          } else if (id == 0x600 + node && in[f].len == 8 && !muted && nout < CANT_MAX_BATCH) {
            /* SDO download: acknowledge, keep 0x6060 */
            if (d[1] == 0x60 && d[2] == 0x60)
              dv->mode = d[4];
            hf_can_frame *r = &out[nout++];
            memset(r, 0, sizeof *r);
            r->id = 0x580 + node;
            r->len = 8;
            r->data[0] = 0x60;
            memcpy(&r->data[1], &d[1], 3);
          } else if (id == 0x200 + node && in[f].len >= 4 && dv->nmt == 0x05) {   /* RPDO1 */
            if (!fault_done && o->fault_motor == m && o->fault_at >= 0 && t >= o->fault_at) {
              dv->statusword = 0x08;   /* once: a fault reset then clears it */
              fault_done = 1;
            }
            const uint16_t cw = (uint16_t)(d[0] | d[1] << 8);
            dv->statusword = cia_next_statusword(dv->statusword, dv->controlword, cw);
            dv->controlword = cw;
            dv->torque = (int16_t)(d[2] | d[3] << 8);
          } else if (id == 0x080 && dv->nmt == 0x05 && !muted && nout + 2 <= CANT_MAX_BATCH) {
            /* SYNC: TPDO1 (statusword, position) and TPDO2 (velocity, torque) */
            const double cpr = jm->motor.counts_per_rad > 0 ? jm->motor.counts_per_rad : 1.0;
            const double motor_q = jm->direction * jm->gear_ratio * cur_q[m] + jm->zero_offset;
            const int32_t counts = (int32_t)lround(motor_q * cpr);
            hf_can_frame *t1 = &out[nout++], *t2 = &out[nout++];
            memset(t1, 0, sizeof *t1);
            memset(t2, 0, sizeof *t2);
            t1->id = 0x180 + node;
            t1->len = 6;
            put_le(&t1->data[0], dv->statusword, 2);
            put_le(&t1->data[2], (uint32_t)counts, 4);
            t2->id = 0x280 + node;
            t2->len = 6;
            put_le(&t2->data[0], 0, 4);
            put_le(&t2->data[4], (uint16_t)dv->torque, 2);
          }
        }
      }
      if (nout > 0 && CANT_Send(bus[b], out, nout) > 0) {
        replies += nout;
        for (int f = 0; f < nout; f++)
          if ((out[f].id & 0x780) != 0)   /* CiA 402 answers (MIT replies come from id 0) */
            record_sent(rec, map->buses[b].name, &out[f]);
      }
    }
  }
  if (traj)
    fclose(traj);
  if (rec)
    fclose(rec);
  for (int b = 0; b < map->nbus; b++) {
    if (bus[b]) {
      const cant_stats *cs = CANT_Stats(bus[b]);
      if (cs->rx_kernel_drops)
        printf("hexforce-replay: %s: the kernel dropped %llu frames the recorder was too late "
               "to read: the recording misses them\n", map->buses[b].name,
               (unsigned long long)cs->rx_kernel_drops);
      if (cs->rx_errors || cs->reopens || cs->tx_dropped_netdown || cs->down)
        printf("hexforce-replay: %s: %llu frames in, %llu receive errors, %llu sends lost to a down "
               "interface, %llu reopens%s (last errno %d, last maintenance %d)\n", map->buses[b].name,
               (unsigned long long)cs->rx_frames, (unsigned long long)cs->rx_errors,
               (unsigned long long)cs->tx_dropped_netdown, (unsigned long long)cs->reopens,
               cs->down ? ", down at the end" : "", cs->last_errno, maintain_rc[b]);
    }
    CANT_Close(bus[b]);
  }
  printf("hexforce-replay: played %ld of %ld body states (%.2f cycles at %g Hz) in %.2f s; "
         "%ld frames seen on the bus, %ld replies sent%s\n",
         published, n, o->cycles, o->rate, mono() - start, frames, replies,
         reopened ? "; an interface reopened afresh" : "");
  if (side.have_status) {
    const hexforce_status_t *s = &side.last_status;
    static const char *const states[] = {"IDLE", "RUNNING", "SAFE", "ESTOP"};
    printf("hexforced (last status): %s (%s); %lld ticks, %lld overruns, wake-up p50 %.0f us, "
           "p99 %.0f us, max %.0f us; %lld body states received, %lld rejected\n",
           s->state >= 0 && s->state < 4 ? states[s->state] : "?", s->reason,
           (long long)s->ticks, (long long)s->overruns, s->wake_p50_us, s->wake_p99_us,
           s->wake_max_us, (long long)s->inputs_received,
           (long long)(s->inputs_received - s->inputs_used - s->inputs_superseded));
  } else {
    printf("hexforced: no status message seen (is it running, on the same LCM URL?)\n");
  }
  if (side.log)
    lcm_eventlog_destroy(side.log);
  if (side.have_status)
    hexforce_status_t_decode_cleanup(&side.last_status);
  lcm_destroy(lcm);
  return 0;
}

int main(int argc, char **argv)
{
  options o;
  if (parse(argc, argv, &o) != 0)
    return 2;
  char err[512];
  hf_robot robot;
  jm_map map;
  hf_daemon_settings set;
  if (RCFG_Load(o.config, &robot, err, sizeof err) || RCFG_LoadJointMap(o.config, &map, err, sizeof err) ||
      RCFG_LoadDaemon(o.config, &set, err, sizeof err)) {
    fprintf(stderr, "hexforce-replay: %s\n", err);
    return 2;
  }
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
  signal(SIGINT, on_signal);
  signal(SIGTERM, on_signal);
  /* upstream in real time: a stalled sender makes the input jump, so take
   * the real-time scheduler where permitted (quietly: it is a test tool) */
  if (!o.write_log && !o.verify_file) {
    struct sched_param sp = {.sched_priority = 40};
    sched_setscheduler(0, SCHED_FIFO, &sp);
  }
  if (o.write_log)
    return write_log(&o, &sc, &robot);
  if (!o.verify_file) {
    const int rc = play(&o, &sc, &robot, &map);
    if (rc != 0 || !o.verify)
      return rc;
  }
  rv_options vo;
  RV_SetDefaults(&vo);
  vo.rate = o.rate;
  vo.max_gap = o.max_gap;
  vo.damping_kd = set.damping_kd;
  vo.forces_csv = o.forces_csv;
  rv_report rep;
  if (RV_VerifyFile(o.verify_file ? o.verify_file : o.record, &robot, &map, &sc, &vo, &rep, err,
                    sizeof err) != 0) {
    fprintf(stderr, "hexforce-replay: %s\n", err);
    return 2;
  }
  RV_Print(&rep, &robot, stdout);
  return rep.failed_checks ? 1 : 0;
}
