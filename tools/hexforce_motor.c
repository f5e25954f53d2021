/*
 * hexforce-motor: bring-up tool for one motor or all of them, through the
 * joint map of a robot configuration.
 *
 *   hexforce-motor [--config FILE] [--dry-run] (--joint LEG.JOINT | --all) COMMAND
 *     enable | disable | zero
 *     set Q QD KP KD TAU     one setpoint, joint side (rad, rad/s, N m/rad, N m s/rad, N m)
 *     stream [SECONDS]       decoded feedback of the selected motors (default 5 s)
 *   hexforce-motor [--config FILE] budget [RATE_HZ]   the bus-budget table
 *
 * --dry-run prints the frames in candump format instead of sending them
 * (nothing is opened). Exit status: 0 done, 1 a bus or send failed, 2 a
 * usage or configuration error (and a bus budget over 100 %).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "config/robot_config.h"
#include "drivers/can_transport.h"
#include "drivers/candump.h"
#include "drivers/joint_map.h"

static void usage(FILE *f)
{
  fprintf(f,
          "usage: hexforce-motor [--config FILE] [--dry-run] (--joint LEG.JOINT | --all) COMMAND\n"
          "  COMMAND: enable | disable | zero | set Q QD KP KD TAU | stream [SECONDS]\n"
          "       hexforce-motor [--config FILE] budget [RATE_HZ]\n"
          "  --config FILE  robot configuration with the joint map (default %s)\n"
          "  --dry-run      print the frames (candump format) instead of sending them\n"
          "  --version, --help\n",
          RCFG_DefaultPath());
}

static double now_realtime(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int parse_number(const char *s, double *out)
{
  char *end;
  errno = 0;
  *out = strtod(s, &end);
  return end != s && *end == '\0' && errno != ERANGE && isfinite(*out) ? 0 : -1;
}

/* Frames of one command for motor i, written or sent. */
typedef struct {
  const jm_map *map;
  int dry_run;
  cant_bus *bus[JM_MAX_BUSES];
  motor_state state[JM_MOTORS];
  int failures;
} session;

static int emit(session *s, int bus, const hf_can_frame *frames, int n)
{
  if (n <= 0)
    return n;
  if (s->dry_run) {
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    for (int i = 0; i < n; i++) {
      cdl_record r;
      memset(&r, 0, sizeof r);
      r.sec = ts.tv_sec;
      r.nsec = (int32_t)ts.tv_nsec;
      snprintf(r.ifname, sizeof r.ifname, "%s", s->map->buses[bus].name);
      r.frame = frames[i];
      char line[96];
      if (CDL_Format(&r, 6, line, sizeof line) < 0)
        return -1;
      puts(line);
    }
    return n;
  }
  const int r = CANT_Send(s->bus[bus], frames, n);
  if (r < 0) {
    fprintf(stderr, "hexforce-motor: %s: send: %s\n", s->map->buses[bus].name, strerror(-r));
    s->failures++;
  }
  return r;
}

static int open_buses(session *s, const int *selected)
{
  for (int b = 0; b < s->map->nbus; b++) {
    uint32_t ids[CANT_MAX_FILTERS];
    int used = 0;
    for (int i = 0; i < JM_MOTORS; i++)
      used |= selected[i] && s->map->motors[i].bus == b;
    const int nids = JM_ReplyIds(s->map, b, selected, ids, CANT_MAX_FILTERS);
    if (nids < 0) {
      fprintf(stderr, "hexforce-motor: %s: more than %d reply ids to listen to at once; "
                      "select fewer (--joint)\n", s->map->buses[b].name, CANT_MAX_FILTERS);
      return -1;
    }
    if (!used)
      continue;
    char err[256];
    s->bus[b] = CANT_Open(s->map->buses[b].name, ids, nids, err, sizeof err);
    if (!s->bus[b]) {
      fprintf(stderr, "hexforce-motor: %s\n", err);
      return -1;
    }
  }
  return 0;
}

static void stream(session *s, const int *selected, double seconds)
{
  const double end = now_realtime() + seconds;
  const motor_driver *sync_bus[JM_MAX_BUSES] = {0};   /* a driver whose drives report on sync */
  for (int i = 0; i < JM_MOTORS; i++)
    if (selected[i] && s->map->motors[i].driver->sync)
      sync_bus[s->map->motors[i].bus] = s->map->motors[i].driver;
  while (now_realtime() < end) {
    for (int b = 0; b < s->map->nbus; b++) {
      if (!s->bus[b])
        continue;
      if (sync_bus[b]) {   /* cyclic synchronous drives report on SYNC */
        hf_can_frame sync[2];
        const int n = sync_bus[b]->sync(sync, 2);
        if (n > 0)
          emit(s, b, sync, n);
      }
      hf_can_frame in[CANT_MAX_BATCH];
      cant_rx_meta meta[CANT_MAX_BATCH];
      const int n = CANT_Receive(s->bus[b], in, meta, CANT_MAX_BATCH);
      if (n < 0) {
        fprintf(stderr, "hexforce-motor: %s: receive: %s\n", s->map->buses[b].name, strerror(-n));
        s->failures++;
        return;
      }
      for (int k = 0; k < n; k++)
        for (int i = 0; i < JM_MOTORS; i++) {
          const jm_motor *m = &s->map->motors[i];
          motor_feedback fb, jfb;
          if (!selected[i] || m->bus != b ||
              m->driver->decode(&m->motor, &s->state[i], &in[k], now_realtime(), &fb) != 1)
            continue;
          JM_ToJoint(m, &fb, &jfb);
          printf("%.6f leg %d joint %d  q %+.4f rad  qd %+.3f rad/s  tau %+.3f N m", 1e-9 * (double)meta[k].rx_realtime_ns,
                 i / 3 + 1, i % 3 + 1, jfb.q, jfb.qd, jfb.tau);
          if (jfb.has_temperature)
            printf("  %.0f C", jfb.temperature);
          if (jfb.has_error)
            printf("  error 0x%X", (unsigned)jfb.error);
          putchar('\n');
        }
    }
    const struct timespec pause = {0, 2000000};
    nanosleep(&pause, NULL);
  }
}

int main(int argc, char **argv)
{
  const char *config = RCFG_DefaultPath();
  int dry_run = 0, all = 0, leg = 0, joint = 0;
  int i = 1;
  for (; i < argc && argv[i][0] == '-'; i++) {
    if (strcmp(argv[i], "--config") == 0 && i + 1 < argc) {
      config = argv[++i];
    } else if (strcmp(argv[i], "--dry-run") == 0) {
      dry_run = 1;
    } else if (strcmp(argv[i], "--all") == 0) {
      all = 1;
    } else if (strcmp(argv[i], "--joint") == 0 && i + 1 < argc) {
      char extra;
      if (sscanf(argv[++i], "%d.%d%c", &leg, &joint, &extra) != 2 || leg < 1 || leg > 6 ||
          joint < 1 || joint > 3) {
        fprintf(stderr, "hexforce-motor: --joint: expected LEG.JOINT with leg 1..6 and joint 1..3, got '%s'\n",
                argv[i]);
        return 2;
      }
    } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
      usage(stdout);
      return 0;
    } else if (strcmp(argv[i], "--version") == 0) {
      printf("hexforce-motor %s\n", HEXFORCE_VERSION);
      return 0;
    } else {
      fprintf(stderr, "hexforce-motor: unknown option '%s'\n", argv[i]);
      usage(stderr);
      return 2;
    }
  }
  if (i >= argc) {
    usage(stderr);
    return 2;
  }
  const char *cmd = argv[i++];
  jm_map map;
  char err[512];
  if (RCFG_LoadJointMap(config, &map, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-motor: %s\n", err);
    return 2;
  }

  if (strcmp(cmd, "budget") == 0) {
    double rate = 500.0;
    if (i < argc && (parse_number(argv[i], &rate) != 0 || !(rate > 0.0))) {
      fprintf(stderr, "hexforce-motor: budget: rate '%s' is not a positive number\n", argv[i]);
      return 2;
    }
    bb_bus buses[JM_MAX_BUSES];
    const int over = JM_Budget(&map, rate, 10.0, buses);
    char table[4096];
    BB_FormatTable(buses, map.nbus, rate, table, sizeof table);
    fputs(table, stdout);
    if (over != 0) {
      fprintf(stderr, "hexforce-motor: %d bus(es) over 100 %% at %g Hz: this configuration is refused\n",
              over, rate);
      return 2;
    }
    return 0;
  }

  if (!all && leg == 0) {
    fprintf(stderr, "hexforce-motor: %s: say which motor (--joint LEG.JOINT) or --all\n", cmd);
    return 2;
  }
  int selected[JM_MOTORS];
  for (int k = 0; k < JM_MOTORS; k++)
    selected[k] = all || k == 3 * (leg - 1) + (joint - 1);

  motor_setpoint sp = {0, 0, 0, 0, 0};
  double seconds = 5.0;
  if (strcmp(cmd, "set") == 0) {
    double v[5];
    if (argc - i != 5) {
      fprintf(stderr, "hexforce-motor: set: expected Q QD KP KD TAU\n");
      return 2;
    }
    static const char *const names[5] = {"Q", "QD", "KP", "KD", "TAU"};
    for (int k = 0; k < 5; k++)
      if (parse_number(argv[i + k], &v[k]) != 0) {
        fprintf(stderr, "hexforce-motor: set: %s = '%s' is not a finite number\n", names[k], argv[i + k]);
        return 2;
      }
    sp = (motor_setpoint){v[0], v[1], v[2], v[3], v[4]};
  } else if (strcmp(cmd, "stream") == 0) {
    if (i < argc && (parse_number(argv[i], &seconds) != 0 || seconds <= 0.0)) {
      fprintf(stderr, "hexforce-motor: stream: '%s' is not a positive number of seconds\n", argv[i]);
      return 2;
    }
    if (dry_run) {
      fprintf(stderr, "hexforce-motor: stream reads the bus: not with --dry-run\n");
      return 2;
    }
  } else if (strcmp(cmd, "enable") != 0 && strcmp(cmd, "disable") != 0 && strcmp(cmd, "zero") != 0) {
    fprintf(stderr, "hexforce-motor: unknown command '%s'\n", cmd);
    usage(stderr);
    return 2;
  }

  session s;
  memset(&s, 0, sizeof s);
  s.map = &map;
  s.dry_run = dry_run;
  for (int k = 0; k < JM_MOTORS; k++)
    MOT_InitState(&s.state[k]);
  if (!dry_run && open_buses(&s, selected) != 0)
    return 1;
  if (strcmp(cmd, "stream") == 0) {
    stream(&s, selected, seconds);
  } else {
    for (int k = 0; k < JM_MOTORS; k++) {
      if (!selected[k])
        continue;
      jm_motor *m = &map.motors[k];
      hf_can_frame out[4];
      int n;
      unsigned clamped = 0;
      if (strcmp(cmd, "enable") == 0) {
        n = m->driver->enable(&m->motor, &s.state[k], out, 4);
        if (n >= 0 && m->driver->poll)
          fprintf(stderr, "hexforce-motor: leg %d joint %d: %s: only the bring-up's first step "
                          "(its SDO writes, NMT start and enable sequence need the drive's "
                          "answers, cycle by cycle: hexforced does them)\n", k / 3 + 1, k % 3 + 1,
                  m->driver->name);
      } else if (strcmp(cmd, "disable") == 0) {
        n = m->driver->disable(&m->motor, &s.state[k], out, 4);
      } else if (strcmp(cmd, "zero") == 0) {
        n = m->driver->set_zero(&m->motor, &s.state[k], out, 4);
        if (n == 0)
          fprintf(stderr, "hexforce-motor: leg %d joint %d: %s drives are zeroed with the joint map's "
                          "zero_offset, not a frame\n", k / 3 + 1, k % 3 + 1, m->driver->name);
      } else {
        /* set: the operator says the motor is enabled (this process did
         * not see it happen); the driver would otherwise send a zero command */
        s.state[k].enable_requested = 1;
        motor_setpoint msp;
        JM_ToMotor(m, &sp, &msp);
        n = m->driver->encode(&m->motor, &s.state[k], &msp, out, 4, &clamped);
        if (clamped)
          fprintf(stderr, "hexforce-motor: leg %d joint %d: setpoint clamped to the drive's range (mask 0x%X)\n",
                  k / 3 + 1, k % 3 + 1, clamped);
      }
      if (n < 0) {
        fprintf(stderr, "hexforce-motor: leg %d joint %d: cannot encode (%d)\n", k / 3 + 1, k % 3 + 1, n);
        return 2;
      }
      if (emit(&s, m->bus, out, n) < 0 && dry_run)
        return 1;
    }
  }
  if (fflush(stdout) != 0)
    s.failures++;
  for (int b = 0; b < map.nbus; b++)
    CANT_Close(s.bus[b]);
  return s.failures ? 1 : 0;
}
