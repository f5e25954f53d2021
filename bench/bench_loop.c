/*
 * bench_loop.c: hexforce-bench-loop, the daemon's tick and its wake-ups.
 *
 * 1. The tick's CPU time by stage, over the paper's crawl (tripods and
 *    double support, reduced and QP) through the daemon's own modules on six
 *    socketpair buses whose far ends answer like MIT drives (between ticks,
 *    untimed): receive (body state decoded and checked), solve (IK +
 *    force distribution), encode (faults, safety, setpoints, limits,
 *    frames), send (frames handed to the kernel); the total is "state
 *    decoded to frames handed to the kernel". Reading the replies, which the
 *    loop does between ticks, and IK alone (for scale) are timed beside.
 * 2. Wake-up latency at --rate: a bare clock_nanosleep loop and the loop
 *    doing the tick each period, in alternating slices of the same run, so
 *    that the machine's drift falls on both alike. Missed ticks: wake-ups
 *    later than one period.
 *
 * Prints median and p99 of every figure, and the verdicts against the
 * targets of issue 4 (tick median <= 10 us, p99 <= 30 us; wake p99 <= 1.2 x
 * the bare loop's; no missed tick beyond the bare loop's).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "config/robot_config.h"
#include "daemon/controller.h"
#include "daemon/loop_stats.h"
#include "daemon/motor_io.h"
#include "hexforce_body_state_t.h"
#include "sim_replay/drive_emu.h"
#include "sim_replay/paper_crawl.h"

static int64_t now_ns(void)
{
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
  const double x = *(const double *)a, y = *(const double *)b;
  return x < y ? -1 : x > y;
}

static double quantile(double *x, int n, double q)
{
  qsort(x, (size_t)n, sizeof *x, cmp_double);
  int k = (int)ceil(q * n) - 1;
  return x[k < 0 ? 0 : k >= n ? n - 1 : k];
}

static controller *ctl;
static ctl_output out;
static hf_robot robot;
static jm_map map;
static mio *io;
static int peer[JM_MAX_BUSES];
static pc_scenario scenario;

/* The crawl's body state at t (the body at the origin, feet as the crawl
 * gives them in the body frame). */
static void crawl_state(double t, int64_t seq, hexforce_body_state_t *m)
{
  pc_state st;
  PC_State(&scenario, &robot, t, &st);
  memset(m, 0, sizeof *m);
  m->seq = seq;
  m->orientation[0] = 1.0;
  for (int j = 0; j < HF_LEGS; j++) {
    memcpy(m->feet[j], st.problem.feet[j], sizeof m->feet[j]);
    m->mode[j] = (int8_t)st.problem.mode[j];
  }
  m->delta = st.problem.delta;
  memcpy(m->load, st.problem.load, sizeof m->load);
}

/* The drives (sim_replay's emulation): a reply per command frame received.
 * Run between ticks, untimed, in part 1. (A thread on the other core would
 * be closer to real drives, but on AF_UNIX every send then wakes it, which
 * real CAN does not, and the send figure would carry that cost.) The peer
 * carries struct can_frame: id (4 bytes, host order), length, 3 pad, data. */
static demu drives;

static void answer(void)
{
  for (int b = 0; b < map.nbus; b++) {
    unsigned char rec[16];
    while (read(peer[b], rec, sizeof rec) == (ssize_t)sizeof rec) {
      hf_can_frame in, ans[4];
      memcpy(&in.id, rec, 4);
      in.len = rec[4] > 8 ? 8 : rec[4];
      memcpy(in.data, &rec[8], 8);
      const int n = DEMU_Receive(&drives, b, &in, ans, 4);
      for (int k = 0; k < n; k++) {
        unsigned char rep[16] = {0};
        memcpy(rep, &ans[k].id, 4);
        rep[4] = ans[k].len;
        memcpy(&rep[8], ans[k].data, 8);
        if (write(peer[b], rep, sizeof rep) != (ssize_t)sizeof rep)
          return;
      }
    }
  }
}

/* Part 2: the far ends swallow the frames (no replies: the bench's
 * controller does not check motor liveness), so that the loaded loop does
 * the daemon's own work and nothing else. */
static void swallow(void)
{
  for (int b = 0; b < map.nbus; b++) {
    unsigned char rec[16 * 32];
    while (read(peer[b], rec, sizeof rec) > 0) {
    }
  }
}

typedef struct {
  double replies, decode, solve, encode, send, total, ik;
} tick_times;

static uint8_t packet[1024];

/* One tick of the daemon at crawl time t; stage times in ns. */
static void one_tick(double t, int64_t seq, double now, tick_times *tt, int replies)
{
  hexforce_body_state_t m;
  crawl_state(t, seq, &m);
  const int n = hexforce_body_state_t_encode(packet, 0, sizeof packet, &m);
  ctl_bus_health health[JM_MAX_BUSES];
  /* between ticks: the replies of the last one */
  const int64_t r0 = now_ns();
  MIO_Receive(io, ctl, now);
  MIO_Health(io, health);
  /* the tick: state decoded ... frames handed to the kernel */
  const int64_t t0 = now_ns();
  CTL_BodyState(ctl, packet, n, now);
  const int64_t t1 = now_ns();
  CTL_Tick(ctl, now, health, &out);
  const int64_t t2 = now_ns();
  MIO_Send(io, &out);
  const int64_t t3 = now_ns();
  if (tt) {
    tt->replies = (double)(t0 - r0);
    tt->decode = (double)(t1 - t0);
    tt->solve = (double)CTL_StageNs(ctl, CTL_STAGE_SOLVE);
    tt->encode = (double)(t2 - t1) - tt->solve;
    tt->send = (double)(t3 - t2);
    tt->total = (double)(t3 - t0);
    double q[HF_LEGS][HF_JOINTS], jac[HF_LEGS][3][HF_JOINTS];
    kin_status ks[HF_LEGS];
    int bad[HF_LEGS];
    fd_problem p;
    body_verdict v;
    BODY_Convert(&m, 0, 0, 1e-3, &p, &v);
    const int64_t k0 = now_ns();
    KIN_InverseAll(&robot, (const double(*)[3])p.feet, q, jac, ks, bad);
    tt->ik = (double)(now_ns() - k0);
  }
  if (replies)
    answer();
  else
    swallow();
}

static void report(const char *name, double *x, int n, const char *unit, double scale)
{
  const double p50 = quantile(x, n, 0.5), p99 = quantile(x, n, 0.99);
  printf("  %-28s median %8.2f %s   p99 %8.2f %s   max %8.2f %s\n", name, p50 * scale, unit,
         p99 * scale, unit, x[n - 1] * scale, unit);
}

int main(int argc, char **argv)
{
  const char *config = NULL;
  double seconds = 60.0, rate = 1000.0;
  int ticks = 20000;
  static const char usage[] =
    "usage: hexforce-bench-loop --config FILE [--ticks N] [--seconds S] [--rate HZ]\n";
  for (int i = 1; i < argc; i++) {
    if (!strcmp(argv[i], "--config") && i + 1 < argc) config = argv[++i];
    else if (!strcmp(argv[i], "--seconds") && i + 1 < argc) seconds = atof(argv[++i]);
    else if (!strcmp(argv[i], "--rate") && i + 1 < argc) rate = atof(argv[++i]);
    else if (!strcmp(argv[i], "--ticks") && i + 1 < argc) ticks = atoi(argv[++i]);
    else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
      fputs(usage, stdout);
      return 0;
    } else if (!strcmp(argv[i], "--version")) {
      printf("hexforce-bench-loop %s\n", HEXFORCE_VERSION);
      return 0;
    }
    else {
      fprintf(stderr, "hexforce-bench-loop: unknown or incomplete argument '%s'\n%s", argv[i], usage);
      return 2;
    }
  }
  if (!config || !(seconds > 0) || !(rate >= 10 && rate <= 5000) || ticks < 100) {
    fprintf(stderr, "hexforce-bench-loop: --config FILE is needed; seconds > 0, rate 10..5000, ticks >= 100\n");
    return 2;
  }
  char err[512];
  static hf_config cfg;
  if (RCFG_LoadConfig(config, &cfg, err, sizeof err) != 0) {
    fprintf(stderr, "hexforce-bench-loop: %s\n", err);
    return 2;
  }
  if (!cfg.have_joint_map) {
    fprintf(stderr, "hexforce-bench-loop: %s: joints: missing\n", config);
    return 2;
  }
  robot = cfg.robot;
  map = cfg.map;
  hf_daemon_settings set = cfg.daemon;
  if (DEMU_Init(&drives, &map) != 0) {
    fprintf(stderr, "hexforce-bench-loop: a joint's protocol has no drive emulation\n");
    return 2;
  }
  set.auto_enable = 1;
  set.auto_recover = 1;   /* part 2 moves from simulated to real time */
  set.motor_timeout_s = 0.0;   /* part 2 has no replies */
  set.input_timeout_s = 1.0;
  ctl = CTL_Initialise(&robot, &map, &set, 0, err, sizeof err);
  if (!ctl) {
    fprintf(stderr, "hexforce-bench-loop: %s\n", err);
    return 2;
  }
  CTL_SetClock(ctl, now_ns);
  int fds[JM_MAX_BUSES];
  for (int b = 0; b < map.nbus; b++) {
    int sv[2];
    if (socketpair(AF_UNIX, SOCK_SEQPACKET | SOCK_NONBLOCK, 0, sv) != 0) {
      perror("socketpair");
      return 1;
    }
    fds[b] = sv[0];
    peer[b] = sv[1];
  }
  io = MIO_OpenFds(&map, fds, NULL, err, sizeof err);
  if (!io) {
    fprintf(stderr, "hexforce-bench-loop: %s\n", err);
    return 1;
  }
  PC_SetPaperDefaults(&scenario);
  const int fifo = sched_setscheduler(0, SCHED_FIFO, &(struct sched_param){.sched_priority = 50}) == 0;
  const int locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  printf("hexforce-bench-loop: %s; SCHED_FIFO %s, mlockall %s\n", config, fifo ? "on" : "off (not permitted)",
         locked ? "on" : "off");

  /* 1. the tick by stage */
  const double period = 1.0 / rate;
  for (int k = 0; k < 500; k++)   /* warm-up: caches, the solver's warm start, RUNNING */
    one_tick(k * 0.002, k + 1, 1.0 + k * period, NULL, 1);
  double *st[7];
  for (int s = 0; s < 7; s++)
    st[s] = malloc(sizeof(double) * (size_t)ticks);
  int infeasible = 0;
  for (int k = 0; k < ticks; k++) {
    tick_times tt;
    one_tick((500 + k) * 0.002, 501 + k, 1.0 + (500 + k) * period, &tt, 1);
    st[0][k] = tt.decode;
    st[1][k] = tt.solve;
    st[2][k] = tt.encode;
    st[3][k] = tt.send;
    st[4][k] = tt.total;
    st[5][k] = tt.ik;
    st[6][k] = tt.replies;
    infeasible += CTL_Result(ctl)->status != FD_OK;
  }
  printf("tick CPU time over %d ticks of the crawl (%.1f gait cycles; %d ticks not ok; state %s):\n",
         ticks, ticks * 0.002 / PC_Period(&scenario), infeasible, SAF_StateName(CTL_State(ctl)));
  report("between ticks: replies read", st[6], ticks, "us", 1e-3);
  report("receive (state decoded)", st[0], ticks, "us", 1e-3);
  report("solve (IK + forces)", st[1], ticks, "us", 1e-3);
  report("  of which IK (alone)", st[5], ticks, "us", 1e-3);
  report("encode (safety, setpoints)", st[2], ticks, "us", 1e-3);
  report("send (6 x sendmmsg)", st[3], ticks, "us", 1e-3);
  report("total: state -> kernel", st[4], ticks, "us", 1e-3);
  const double tick_p50 = quantile(st[4], ticks, 0.5) * 1e-3, tick_p99 = quantile(st[4], ticks, 0.99) * 1e-3;
  printf("  target: median <= 10 us: %s (%.2f); p99 <= 30 us: %s (%.2f)\n", tick_p50 <= 10 ? "met" : "MISSED",
         tick_p50, tick_p99 <= 30 ? "met" : "MISSED", tick_p99);

  /* 2. wake-up latency, bare and loaded, alternating slices */
  const int slices = 6;
  const long per_slice = (long)(seconds * rate / slices);
  const long total = per_slice * slices;
  double *bare = malloc(sizeof(double) * (size_t)total), *loaded = malloc(sizeof(double) * (size_t)total);
  long nb = 0, nl = 0, miss_b = 0, miss_l = 0;
  int64_t seq = 1000000;
  for (int s = 0; s < 2 * slices; s++) {
    const int with_tick = s % 2;
    struct timespec next;
    clock_gettime(CLOCK_MONOTONIC, &next);
    for (long k = 0; k < per_slice; k++) {
      next.tv_nsec += (long)(period * 1e9);
      while (next.tv_nsec >= 1000000000L) {
        next.tv_nsec -= 1000000000L;
        next.tv_sec++;
      }
      while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, NULL) == EINTR) {
      }
      struct timespec woke;
      clock_gettime(CLOCK_MONOTONIC, &woke);
      const double late = (double)(woke.tv_sec - next.tv_sec) + 1e-9 * (double)(woke.tv_nsec - next.tv_nsec);
      if (with_tick) {
        loaded[nl++] = late;
        miss_l += late > period;
        const double now = (double)woke.tv_sec + 1e-9 * woke.tv_nsec;
        one_tick((double)(seq % 100000) * 0.002, seq, now, NULL, 0);
        seq++;
      } else {
        bare[nb++] = late;
        miss_b += late > period;
      }
    }
  }
  printf("wake-up latency at %.0f Hz, %.0f s each, in %d alternating slices:\n", rate, seconds, slices);
  report("bare clock_nanosleep loop", bare, (int)nb, "us", 1e6);
  report("loop with the tick", loaded, (int)nl, "us", 1e6);
  const double bp99 = quantile(bare, (int)nb, 0.99), lp99 = quantile(loaded, (int)nl, 0.99);
  printf("  missed ticks (late > 1 period): bare %ld, with the tick %ld\n", miss_b, miss_l);
  printf("  target: p99 <= 1.2 x bare: %s (%.2f x); missed <= bare's: %s\n",
         lp99 <= 1.2 * bp99 ? "met" : "MISSED", lp99 / bp99, miss_l <= miss_b ? "met" : "MISSED");
  MIO_Close(io);
  CTL_Finalise(ctl);
  return 0;
}
